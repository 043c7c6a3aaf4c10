"""The README's ``lfd`` command lines compose and validate as written (the pre-flight every command runs):
an example that names a moved or misspelt key fails here, not in a new user's terminal."""

import shlex

import pytest

from tests.conftest import ROOT

# examples that need what a user brings (their bags and marker layout, their plugin, a SLURM cluster) or
# that are flags rather than a run (--help, --cfg, --describe, --config-dir)
NEEDS_THE_USERS = ("demos=rosbag", "my_filter", "hydra/launcher=slurm")


def _examples() -> list[list[str]]:
    out = []
    for line in (ROOT / "README.md").read_text().splitlines():
        if not line.startswith(".venv/bin/lfd ") or any(n in line for n in NEEDS_THE_USERS):
            continue
        words = shlex.split(line.split("  #")[0], comments=True)[1:]
        if not any(w.startswith("--") for w in words):
            out.append(words)
    return out


EXAMPLES = _examples()


def test_the_readme_has_examples_to_check():
    assert len(EXAMPLES) >= 15 and any("regressor=tpgmm" in e for e in EXAMPLES)


@pytest.mark.parametrize("argv", EXAMPLES, ids=[" ".join(e) for e in EXAMPLES])
def test_a_readme_example_passes_the_pre_flight(argv):
    from lfd.app import preflight
    from lfd.composition import discover

    discover(["plugins"])
    assert preflight(argv), argv  # one validated config per job; a mistake raises one ConfigError line
