"""The README's stage table is what ``python -m lfd.studies.readme_table`` prints for a run of the
committed default config: the table's source (docs/readme_run.json) carries that run's stage
hashes, which must be the committed config's; the times, which are the machine's, are not in it."""

from __future__ import annotations

import json
import subprocess
import sys

import lfd
from lfd.pipeline import stage_hashes
from lfd.stages import SPECS
from lfd.studies.readme_table import README, SOURCE, block_in, readme_block


def test_readme_table_is_what_the_command_prints_for_the_committed_config(tmp_path):
    source = json.loads(SOURCE.read_text())
    block = block_in(README.read_text())
    assert block is not None, f"{README}: the generated stage table's markers are missing"
    assert block == readme_block(source), "README.md's table is not its source's: rerun readme_table --write"
    (tmp_path / "summary.json").write_text(json.dumps(source))
    r = subprocess.run(
        [sys.executable, "-m", "lfd.studies.readme_table", str(tmp_path)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0 and r.stdout.strip() == block, r.stderr
    ran = {k: v["config_hash"] for k, v in source["stages"].items()}
    committed = stage_hashes(lfd.compose([]), SPECS)
    stale = [k for k in ran if ran[k] != committed.get(k)]
    assert not stale, (
        f"the README's run is not of the committed config (stages {stale} differ): run `lfd "
        "run_dir=R` and `python -m lfd.studies.readme_table R --write`"
    )
    assert " s " not in block.split("\n", 3)[3], "no times in the README's table"
