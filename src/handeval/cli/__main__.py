"""``python -m handeval.cli``: the ``handeval`` command without its console script."""

from handeval.cli import main

main()
