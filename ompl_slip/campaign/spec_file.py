"""A campaign spec as written: a JSON (or YAML) file or a parsed mapping, read into a
:class:`~ompl_slip.campaign.spec.Campaign`, with every error naming the file and the entry.

A campaign is described once, in a small JSON (or YAML) file or by the CLI's flags::

    {"scenarios": ["slope15", {"scenario": "crater", "goal": [12, 9]}],
     "terrains": [{"name": "site-a", "file": "dem.tif", "resolution": 0.2,
                   "start": [3, 4, 90], "goal": [40, 22], "goal_tolerance": 0.5}],
     "masses": [20, 50, 80], "alphas": [0.7, 0.9], "planners": ["RRT", "KPIECE1"],
     "propagators": ["ideal"], "seeds": 10, "time_limit": 10}

``scenarios`` are names of ``terrains/scenarios.json`` (optionally with their start, goal, goal
tolerance or resolution overridden); ``terrains`` are files for :meth:`Terrain.load`, relative to
the spec file, with a start ``[x m, y m, yaw deg]`` and a goal ``[x m, y m]`` (yaw in degrees, as in
``scenarios.json``). ``seeds`` is a count ``N`` (seeds 0..N-1), a list, or
``{"start": S, "count": N}``. Every key but one of ``scenarios``/``terrains`` has a default
(:class:`Campaign`). Unknown keys are refused, naming the valid ones.

Instead of the grid (``masses`` x ``alphas`` x ``planners`` x ``propagators``), ``cases`` lists
the cases one by one, each a :class:`Case`: ``[{"label": "light", "mass": 20}, {"mass": 80,
"alpha": 0.9, "planner": "KPIECE1", "time_limit": 20}]`` (a missing key takes the campaign's
default, ``time_limit`` the campaign's; a missing label is made from the parameters). A sweep (:func:`ompl_slip.campaign.sweep.run_sweep`)
is such a campaign on one site.

``uncertainty`` declares input errors (:mod:`ompl_slip.safety.uncertainty`) for every case, as standard
deviations ``{"slope_deg": 2, "heading_deg": 5, "mass_kg": 10, "speed_relative": 0.05}`` (a key
left out is 0); a listed case may give its own. The runs plan and verify under them, and the
table records them (``slope_sigma_deg`` ... ``speed_sigma``).

What the fields mean and how they are checked: :mod:`ompl_slip.campaign.spec`.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping

from ompl_slip.campaign.spec import SITE_KEYS, Campaign, Case, Site, _number, _short
from ompl_slip.errors import OmplSlipError, ParameterError
from ompl_slip.inputs import read_spec_file
from ompl_slip.pose import Pose

__all__ = ["campaign_from_dict", "load_campaign"]

CAMPAIGN_KEYS = ("name", "scenarios", "terrains", "masses", "alphas", "planners", "propagators",
                 "cases", "seeds", "time_limit", "optimize", "first_solution", "timeout_margin", "dt",
                 "uncertainty")
CASE_KEYS = ("label", "mass", "alpha", "planner", "propagator", "time_limit", "uncertainty")
#: Keys of a campaign file's ``uncertainty`` (as ``InputUncertainty.as_dict`` writes them) -> field.
UNCERTAINTY_KEYS = {"slope_deg": "slope", "heading_deg": "heading", "mass_kg": "mass", "speed_relative": "speed"}


def _check_keys(entry: Any, where: str, keys: Any, what: str) -> None:
    """``entry`` is an object (a mapping) whose keys are all among ``keys`` (else one line
    naming ``where``, the first unknown key and the valid ones)."""
    if not isinstance(entry, Mapping):
        raise ParameterError(f"{where}: expected an object of {what}, got {_short(entry)}")
    extra = [k for k in entry if k not in keys]
    if extra:
        raise ParameterError(f"{where}: unknown key {_short(extra[0])}; valid: {', '.join(keys)}")


def _uncertainty(entry: Any, where: str):
    """The InputUncertainty of a campaign file's ``uncertainty`` object (module docstring)."""
    from ompl_slip.safety.uncertainty import InputUncertainty

    _check_keys(entry, where, UNCERTAINTY_KEYS, f"sigmas ({', '.join(UNCERTAINTY_KEYS)})")
    try:
        return InputUncertainty(**{UNCERTAINTY_KEYS[k]: _number(f"{where} {k}", v) for k, v in entry.items()})
    except OmplSlipError as exc:
        raise type(exc)(f"{where}: {exc}") from None


def _case(entry: Any, where: str) -> Case:
    """A listed case of a campaign file (``cases``: module docstring)."""
    _check_keys(entry, where, CASE_KEYS, "case keys")
    kw: dict[str, Any] = {}
    for key in ("mass", "alpha", "time_limit"):
        if key in entry:
            kw[key] = _number(f"{where} {key}", entry[key])
    if "uncertainty" in entry:
        kw["uncertainty"] = _uncertainty(entry["uncertainty"], f"{where} uncertainty")
    for key in ("planner", "propagator", "label"):
        if key in entry:
            if not (isinstance(entry[key], str) and entry[key]):
                raise ParameterError(f"{where} {key}: expected a non-empty string, got {_short(entry[key])}")
            kw[key] = entry[key]
    if "label" not in kw:
        d = {"mass": 50.0, "alpha": 0.7, "planner": "RRT", "propagator": "ideal", **kw}
        kw["label"] = f"m={d['mass']:g} a={d['alpha']:g} {d['planner']} {d['propagator']}"
        if "time_limit" in kw:
            kw["label"] += f" t={kw['time_limit']:g}"
        if kw.get("uncertainty") is not None:
            kw["label"] += " u=" + ",".join(f"{v:g}" for v in kw["uncertainty"].key()[:4])
    try:
        return Case(**kw)
    except OmplSlipError as exc:
        raise type(exc)(f"{where}: {exc}") from None


def _site(entry: Any, where: str, folder: Path | None, kind: str) -> Site:
    if isinstance(entry, str) and kind == "scenario":
        return Site(name=entry, scenario=entry)
    if not isinstance(entry, Mapping):
        raise ParameterError(f"{where}: expected {'a scenario name or ' if kind == 'scenario' else ''}"
                             f"an object, got {_short(entry)}")
    _check_keys(entry, where, SITE_KEYS, "site keys")
    d = dict(entry)
    if kind == "scenario" and "scenario" not in d:
        raise ParameterError(f"{where}: a scenario entry needs 'scenario' (a name)")
    for key in ("name", "scenario", "file"):
        if key in d and not (isinstance(d[key], str) and d[key]):
            raise ParameterError(f"{where} {key}: expected a non-empty string, got {_short(d[key])}")
    if kind == "terrain":
        if "file" not in d:
            raise ParameterError(f"{where}: a terrain entry needs 'file'")
        f = Path(d["file"])
        d["file"] = str(f if f.is_absolute() or folder is None else folder / f)
    for key, n in (("start", 3), ("goal", 2)):
        if key in d:
            v = d[key]
            if not (isinstance(v, list | tuple) and len(v) == n and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
                raise ParameterError(f"{where} {key}: expected {n} finite numbers"
                                     f"{' [x m, y m, yaw deg]' if n == 3 else ' [x m, y m]'}, got {_short(v)}")
            d[key] = tuple(float(x) for x in v)
    if "start" in d:   # a heading is an angle: any value, kept in [-180, 180) deg
        x, y, yaw = d["start"]
        d["start"] = Pose.degrees(x, y, (yaw + 180.0) % 360.0 - 180.0)
    d.setdefault("name", d.get("scenario") or Path(d["file"]).stem)
    return Site(**d)


def campaign_from_dict(doc: Mapping[str, Any], folder: str | os.PathLike[str] | None = None,
                       where: str = "campaign") -> Campaign:
    """A :class:`Campaign` from a parsed spec (module docstring); ``folder`` anchors relative
    terrain files; ``where`` names the source in error messages."""
    _check_keys(doc, where, CAMPAIGN_KEYS, "campaign keys")
    base = Path(folder) if folder is not None else None
    sites = []
    for key, kind in (("scenarios", "scenario"), ("terrains", "terrain")):
        entries = doc.get(key, [])
        if isinstance(entries, str | Mapping):
            entries = [entries]
        if not isinstance(entries, list):
            raise ParameterError(f"{where} {key}: expected a list, got {_short(entries)}")
        sites += [_site(e, f"{where} {key}[{i}]", base, kind) for i, e in enumerate(entries)]
    kw = {k: doc[k] for k in ("masses", "alphas", "planners", "propagators", "seeds", "time_limit",
                               "optimize", "first_solution", "timeout_margin", "dt", "name") if k in doc}
    if "uncertainty" in doc:
        kw["uncertainty"] = _uncertainty(doc["uncertainty"], f"{where} uncertainty")
    if "cases" in doc:
        entries = doc["cases"]
        if not isinstance(entries, list) or not entries:
            raise ParameterError(f"{where} cases: expected a non-empty list of case objects, got {_short(entries)}")
        kw["cases"] = tuple(_case(e, f"{where} cases[{i}]") for i, e in enumerate(entries))
    try:
        return Campaign(sites=tuple(sites), **kw)
    except OmplSlipError as exc:
        raise type(exc)(f"{where}: {exc}") from None


def load_campaign(path: str | os.PathLike[str]) -> Campaign:
    """Read a campaign spec: ``.json``, or ``.yaml`` / ``.yml`` (needs PyYAML, in the ``campaign`` extra).

    Raises
    ------
    ParameterError
        Naming the file: missing, unreadable, malformed, or a bad key or value.
    """
    p = Path(os.fspath(path))
    doc = read_spec_file(p, "campaign file")
    return campaign_from_dict(doc, p.parent, where=str(p))
