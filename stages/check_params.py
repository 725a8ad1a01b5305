"""DVC stage ``check_params``: validate params.yaml before any other stage runs.

Every stage depends on this stage's output, so DVC runs it first whenever params.yaml changed: a bad value
(``dvc exp run -S weight=maybe``, a typo'd key) stops the pipeline here, with the key named, before DVC
removes the outputs of a stage that would fail on it.  The output holds no params (only that the file is
valid), so a valid change leaves it byte-identical and re-runs nothing downstream by itself."""

from pathlib import Path

from rnr.config import Config
from rnr.io.atomic import atomic_write_json
from stages._common import paths, run_stage

ARGUMENTS = paths("params", "out")


def main(cfg: Config, params: Path, out: Path) -> str:
    # run_stage has loaded params.yaml strictly (an invalid file never gets here); the file named on the
    # command line must be that one
    if params.resolve() != Path("params.yaml").resolve():
        raise SystemExit(f"check_params: --params must be params.yaml (the file the stages read), got {params}")
    atomic_write_json(out, {"params": str(params), "valid": True})
    return f"{params}: every key known, typed and in range"


if __name__ == "__main__":
    run_stage("check_params", main, __doc__, ARGUMENTS)
