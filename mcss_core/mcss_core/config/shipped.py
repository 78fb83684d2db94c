"""The shipped data (``mcss_core/data``: rigs and scenarios) and how a name or a path is resolved to a
file."""
from __future__ import annotations

import os
from pathlib import Path
from typing import List, Optional, Union

from .documents import EXTENSIONS
from .fields import ROOT, ConfigError

__all__ = ["data_dir", "list_rigs", "list_scenarios", "shipped_rig_path", "shipped_scenario_path", "is_bare_name",
           "resolve_name_or_path"]


def data_dir() -> Path:
    """Directory of the shipped data (``mcss_core/data``), next to this package (source tree or install)."""
    return Path(__file__).resolve().parent.parent / "data"


def _list_dir(sub: str) -> List[str]:
    d = data_dir() / sub
    if not d.is_dir():
        return []
    return sorted({p.stem for p in d.iterdir() if p.suffix in EXTENSIONS and p.is_file()})


def list_rigs() -> List[str]:
    """Names of the shipped rigs (e.g. ``['lab_rig', 'paper_sim']``)."""
    return _list_dir("rigs")


def list_scenarios() -> List[str]:
    """Names of the shipped scenarios (scenario1..scenario6, env_8x8x9, env_10x10x9, lab)."""
    return _list_dir("scenarios")


def _shipped_path(sub: str, name: str) -> Optional[Path]:
    for ext in EXTENSIONS:
        p = data_dir() / sub / f"{name}{ext}"
        if p.is_file():
            return p
    return None


def shipped_rig_path(name: str) -> Path:
    p = _shipped_path("rigs", name)
    if p is None:
        raise ConfigError(f"{name}: {ROOT}: unknown shipped rig (shipped: {', '.join(list_rigs())})")
    return p


def shipped_scenario_path(name: str) -> Path:
    p = _shipped_path("scenarios", name)
    if p is None:
        raise ConfigError(f"{name}: {ROOT}: unknown shipped scenario (shipped: {', '.join(list_scenarios())})")
    return p


def is_bare_name(ref: str) -> bool:
    """True when ``ref`` names shipped data (no directory part, no file extension)."""
    return ("/" not in ref and os.sep not in ref and Path(ref).suffix not in EXTENSIONS
            and ref not in (".", ".."))


def resolve_name_or_path(name_or_path: Union[str, os.PathLike], kind: str) -> Path:
    """The file of a shipped name (``kind`` "rigs" or "scenarios") or of a path."""
    if isinstance(name_or_path, str) and is_bare_name(name_or_path):
        return shipped_rig_path(name_or_path) if kind == "rigs" else shipped_scenario_path(name_or_path)
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise ConfigError(f"{name_or_path!r}: {ROOT}: expected a shipped name or a file path")
    return Path(name_or_path)
