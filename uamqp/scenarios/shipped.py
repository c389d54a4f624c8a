"""The scenario files shipped with uamqp (``scenarios/`` of the source tree, installed as the
package data ``uamqp.scenario_files``), and scenario arguments resolved against them."""

from __future__ import annotations

from pathlib import Path

import yaml

from uamqp.errors import ScenarioError

_PACKAGE = Path(__file__).resolve().parents[1]  # the uamqp package folder


def shipped_dir() -> Path:
    """Folder of the shipped scenarios: the installed package data, else (an editable install
    or a checkout) the source tree's ``scenarios/``.

    Raises:
        ScenarioError: neither exists (a broken installation).
    """
    for folder in (_PACKAGE / "scenario_files", _PACKAGE.parent / "scenarios"):
        if (folder / "paper").is_dir():
            return folder
    raise ScenarioError(str(_PACKAGE / "scenario_files"),
                        [("<file>", "the shipped scenario files are missing: reinstall uamqp")])


SWEEPS = "sweeps"
"""The folder of the shipped sweep files (``uamqp sweep``), which are not scenarios."""


def shipped_files(group: str | None = None) -> list[Path]:
    """Sorted shipped scenario files, of one group (``paper``, ``qp``) or of all (the sweep
    files of ``sweeps/`` are not scenarios and not among them)."""
    root = shipped_dir()
    if group:
        return sorted(root.glob(f"{group}/*.yaml"))
    return sorted(p for p in root.glob("*/*.yaml") if p.parent.name != SWEEPS)


def shipped_names() -> list[str]:
    """Names such as ``paper/s6_egj_line`` that :func:`resolve_scenario` accepts."""
    root = shipped_dir()
    return [p.relative_to(root).with_suffix("").as_posix() for p in shipped_files()]


def shipped_qp_names() -> list[str]:
    """The shipped scenarios whose own method is a QP (``method.name: qp-...``), e.g. for
    checking every QP backend on each (the collision and actuator cases included)."""
    root, out = shipped_dir(), []
    for p in shipped_files():
        method = (yaml.safe_load(p.read_text()) or {}).get("method") or {}
        if str(method.get("name", "")).startswith("qp-"):
            out.append(p.relative_to(root).with_suffix("").as_posix())
    return out


def resolve_scenario(arg: str | Path) -> Path:
    """A scenario argument: an existing file, else a shipped one by name, with or without
    ``.yaml`` (``paper/s6_egj_line``), from any directory.

    Raises:
        ScenarioError: neither exists; the message names the nearest shipped names.
    """
    path = Path(arg)
    if path.is_file():
        return path
    root = shipped_dir()
    for candidate in (root / path, root / path.with_name(path.name + ".yaml")):
        if candidate.is_file():
            return candidate
    import difflib

    names = shipped_names()
    near = difflib.get_close_matches(path.with_suffix("").as_posix(), names, n=3, cutoff=0.5)
    hint = (f"did you mean {' or '.join(near)}?" if near
            else "uamqp.scenarios.shipped.shipped_names() lists the shipped ones")
    raise ScenarioError(str(arg), [("<file>", f"no such file, and no shipped scenario of that "
                                    f"name; {hint}")])


def shipped_sweep(arg: str | Path) -> Path:
    """A sweep argument: an existing file, else a shipped sweep by name with or without
    ``.yaml`` (``sweeps/paper_line_payload``, or just ``paper_line_payload``).

    Raises:
        ScenarioError: neither exists; the message lists the shipped sweeps.
    """
    path = Path(arg)
    if path.is_file():
        return path
    root = shipped_dir() / SWEEPS
    for cand in (shipped_dir() / path, root / path, shipped_dir() / f"{path}.yaml",
                 root / f"{path}.yaml"):
        if cand.is_file():
            return cand
    names = ", ".join(f"sweeps/{p.stem}" for p in sorted(root.glob("*.yaml")))
    raise ScenarioError(str(arg), [("<file>", f"no such file, and no shipped sweep of that "
                                    f"name; shipped: {names or '(none)'}")])
