"""Regenerate the golden MJCF files that tests/model/test_golden.py compares against.

Run it after an intended change to the model builder, the design defaults
(design/types.py Contact, Joint), the engine defaults (model/settings.py) or
examples/paper_hand.toml, then review the diff and commit it:

    python tools/regen_golden.py && git diff tests/data/golden/
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "golden"

# (golden file name, build_model keyword arguments) for examples/paper_hand.toml
GOLDEN_MODELS: tuple[tuple[str, dict], ...] = (
    ("paper_hand.xml", {}),
    ("paper_hand_finger0.xml", {"finger": 0}),
)


def golden_texts() -> dict[str, str]:
    """The MJCF text each golden file should hold, as the code builds it now."""
    from handeval.design import load_design
    from handeval.model import model_xml

    design = load_design(ROOT / "examples" / "paper_hand.toml")
    return {name: model_xml(design, **kwargs) for name, kwargs in GOLDEN_MODELS}


def main() -> int:
    GOLDEN.mkdir(parents=True, exist_ok=True)
    for name, text in golden_texts().items():
        path = GOLDEN / name
        old = path.read_text() if path.exists() else None
        path.write_text(text)
        print(f"{'unchanged' if old == text else 'wrote'} {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
