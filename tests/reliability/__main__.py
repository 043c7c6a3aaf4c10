"""``python -m tests.reliability``: run the adversarial catalogue and print its outcome table (one row per
"Must hold" item of issue 31, one column per outcome); exit 1 if any case lands in the last six columns."""

from __future__ import annotations

import sys
import tempfile
from collections import Counter
from pathlib import Path

from tests.reliability.adversarial import CASES, GOOD, LAST, OUTCOMES


def main() -> int:
    from lfd.composition import discover

    discover([])
    counts: dict[int, Counter] = {}
    bad = []
    for c in CASES:
        with tempfile.TemporaryDirectory(prefix=f"lfd_adv_{c.name}_") as tmp:
            outcome = c.run(Path(tmp))
        counts.setdefault(c.item, Counter())[outcome] += 1
        if "-v" in sys.argv:
            print(f"{c.item} {c.name}: {outcome}: {LAST.get('message', '')}")
        if outcome not in GOOD:
            bad.append(f"  item {c.item}: {c.name}: {outcome}")
    width = max(len(o) for o in OUTCOMES)
    print("item  " + "  ".join(f"{o:>{width}}" for o in OUTCOMES))
    for item in sorted(counts):
        print(f"{item:>4}  " + "  ".join(f"{counts[item][o]:>{width}}" for o in OUTCOMES))
    total = sum(counts.values(), Counter())
    print(" all  " + "  ".join(f"{total[o]:>{width}}" for o in OUTCOMES))
    if bad:
        print("not as promised:\n" + "\n".join(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
