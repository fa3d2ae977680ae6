"""A study run as its own process, for the kill-and-resume test: ``python run_field_study.py STORE``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402

from handeval.study import SerialExecutor, open_study  # noqa: E402


def main() -> None:
    with open_study(sys.argv[1], name="kill-test", executor=SerialExecutor(threads=1), quiet=True) as study:
        study.finger_field(common.design(), **common.field_kwargs())
        print(study.summaries[-1].points_computed, ",".join(study.summaries[-1].computed_keys))


if __name__ == "__main__":
    main()
