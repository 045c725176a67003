"""The scenario file: YAML reading, ``base:`` inheritance, overrides, and the sections every side
reads alike (name, duration, rates).

A scenario is one YAML mapping (config/scenarios/paper.yaml). Each side validates its own
sections: the vehicle (quad_sim_node.core.world) the vehicle, payload, disturbances and sensors;
the trajectory node (quad_control.core.trajectory) the trajectory; the tooling
(quad_sitl.scenario) all of them together. This module only reads the file and the common part,
so that neither side imports the other to read a scenario.

``base: NAME_OR_PATH`` merges the file over its parent (mappings key by key, anything else
replaced). A relative path is looked up next to the file; a bare name that is no file there is a
shipped scenario (config/scenarios/NAME.yaml), so a user's scenario anywhere can inherit
``base: paper``.
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml

from quad_common.params import ParamError, from_mapping
from quad_common.timegrid import Rates

CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"


def _installed_config_dirs():
    """Where a wheel / ``pip install`` puts config/ (setup.py data_files): under the install
    prefix (a venv, /usr/local), the user base (``pip install --user``), or a colcon/ament
    share folder."""
    import site
    import sys

    share = Path("share") / "quad_control" / "config"
    seen = []
    for base in (sys.prefix, sys.exec_prefix, getattr(site, "USER_BASE", None) or "",
                 *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if base and Path(base) / share not in seen:
            seen.append(Path(base) / share)
    return seen


def config_dir() -> Path:
    """The config/ folder: the source tree's, else the installed share/quad_control/config
    (found without ament_index; ament's share folder if that is where it is)."""
    if (CONFIG_DIR / "vehicle.yaml").is_file():
        return CONFIG_DIR
    for d in _installed_config_dirs():
        if (d / "vehicle.yaml").is_file():
            return d
    try:  # installed with colcon / ament elsewhere
        from ament_index_python.packages import get_package_share_directory

        d = Path(get_package_share_directory("quad_control")) / "config"
        if d.is_dir():
            return d
    except Exception:  # noqa: BLE001 - not an ament install
        pass
    raise ParamError("cannot find the config/ folder (vehicle.yaml, scenarios/): not in the "
                     f"source tree ({CONFIG_DIR}) nor installed in any of "
                     f"{', '.join(str(d) for d in _installed_config_dirs())}; reinstall the "
                     "package (pip install quad_control)")


def load_yaml(path: Path) -> dict:
    """A YAML file's top-level mapping; ParamError naming the file otherwise."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ParamError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParamError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ParamError(f"{path}: expected a mapping at the top level")
    return data


def merge(base: dict, over: dict) -> dict:
    """``over`` merged into ``base``: mappings key by key, anything else replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def resolve(name_or_path: str | os.PathLike | None) -> Path:
    """A scenario path, or a name looked up in config/scenarios/ (``paper`` -> paper.yaml)."""
    if name_or_path is None:
        return config_dir() / "scenarios" / "paper.yaml"
    p = Path(name_or_path)
    if p.exists() or p.suffix in (".yaml", ".yml"):
        return p
    return config_dir() / "scenarios" / f"{name_or_path}.yaml"


def _load_with_base(path: Path, depth: int = 0) -> dict:
    """The file's mapping merged over its ``base:`` (which may have a base of its own)."""
    data = load_yaml(path)
    if "base" not in data:
        return data
    if depth > 8:
        raise ParamError(f"{path}: base: chain deeper than 8 files (a cycle?)")
    base = data["base"]
    if Path(base).is_absolute():
        parent = Path(base)
    else:
        parent = resolve(path.parent / base)
        if not parent.exists() and not Path(base).suffix:  # a shipped scenario by name
            parent = resolve(base)
    return merge(_load_with_base(parent, depth + 1), {k: v for k, v in data.items() if k != "base"})


def load_mapping(name_or_path=None, overrides: dict | None = None) -> tuple[dict, Path]:
    """The scenario's mapping (``base:`` merged, then ``overrides``) and the file it came from."""
    path = resolve(name_or_path)
    data = _load_with_base(path)
    if overrides:
        data = merge(data, overrides)
    return data, path


def name_of(data: dict, source: str) -> str:
    return str(data.get("name", Path(source).stem))


def duration_s(data: dict) -> float:
    duration = data.get("duration_s", 120.0)
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (
            0.0 < duration <= 1e5):
        raise ParamError(f"duration_s: {duration!r} is out of range (0, 100000] s")
    return float(duration)


def rates(data: dict) -> Rates:
    return from_mapping(Rates, data.get("rates"), "rates")
