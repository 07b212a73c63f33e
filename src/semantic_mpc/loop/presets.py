"""The experiments shipped with the package (``semantic_mpc/experiments``, package data read
with :mod:`importlib.resources`): ``demo.toml`` behind ``semantic-mpc demo``, ``reproduce.toml``
behind ``semantic-mpc reproduce`` (``reproduce-rc.toml`` behind ``reproduce --plant rc``: the
same month on the reference RC plant, with ``mpc-oracle``), the BESTEST 600 spec and the paper's A-box. The repository's
``examples/`` folder links to them, so users copy and edit the same files. Relative paths in
them are taken from that folder.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from semantic_mpc._toml import loads_toml
from semantic_mpc.errors import ConfigError
from semantic_mpc.loop.experiment import Experiment, parse_experiment

__all__ = ["DEMO_TOML", "EXAMPLES_DIR", "REPRODUCE_PLANTS", "REPRODUCE_RC_TOML", "REPRODUCE_TOML",
           "demo_experiment", "reproduce_experiment"]

#: The folder of the shipped experiments (package data).
EXAMPLES_DIR = Path(str(resources.files("semantic_mpc") / "experiments"))
#: The shipped experiment files' text.
DEMO_TOML = (EXAMPLES_DIR / "demo.toml").read_text(encoding="utf-8")
REPRODUCE_TOML = (EXAMPLES_DIR / "reproduce.toml").read_text(encoding="utf-8")
REPRODUCE_RC_TOML = (EXAMPLES_DIR / "reproduce-rc.toml").read_text(encoding="utf-8")
#: ``reproduce --plant``: plant kind -> the shipped experiment file
REPRODUCE_PLANTS: dict[str, str] = {"energyplus": "reproduce.toml", "rc": "reproduce-rc.toml"}

def _parse(text: str, source: str, shared: Path | None) -> Experiment:
    data = loads_toml(text, source=source)
    return parse_experiment(data, source=source, base=EXAMPLES_DIR, shared=shared)


def demo_experiment() -> Experiment:
    """The demo's experiment (embedded defaults)."""
    return _parse(DEMO_TOML, str(EXAMPLES_DIR / "demo.toml"), None)


def reproduce_experiment(shared: Path, *, plant: str = "energyplus") -> Experiment:
    """The paper reproduction with the shared data folder ``shared``, on the EnergyPlus plant
    (``reproduce.toml``) or the reference RC plant (``plant="rc"``: ``reproduce-rc.toml``,
    with ``mpc-oracle``)."""
    if plant not in REPRODUCE_PLANTS:
        raise ConfigError(f"--plant: expected one of {sorted(REPRODUCE_PLANTS)}, got {plant!r}")
    shared = Path(shared).resolve()
    if not (shared / "data").is_dir():
        raise ConfigError(f"--shared: {shared} has no data/ folder; expected the shared data "
                          "folder (e.g. ../shared)")
    name = REPRODUCE_PLANTS[plant]
    text = REPRODUCE_TOML if plant == "energyplus" else REPRODUCE_RC_TOML
    return _parse(text, str(EXAMPLES_DIR / name), shared)
