"""Former import paths keep working (issue 31): ompl_slip._compat is the one table of them.

``FORMER_STATEMENTS`` are the import statements that the README, the docs and the examples have
shown over the package's history (``git log -p -- README.md docs examples``), each run in a
fresh interpreter; a moved path must warn with a DeprecationWarning that names where it went.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import ompl_slip
from ompl_slip import _compat

FORMER_STATEMENTS = [
    "from ompl_slip import InputUncertainty, Problem, plan, robustness",
    "from ompl_slip import PLANNERS",
    "from ompl_slip import PlanningOptions, SlipModel",
    "from ompl_slip import RiskModel, Rover, SlipModel, SlipRiskValidityChecker, Terrain",
    "from ompl_slip import RiskModel, Terrain",
    "from ompl_slip import Rover, RiskModel, PlanningOptions",
    "from ompl_slip import SlipModel",
    "from ompl_slip import Terrain",
    "from ompl_slip.campaign import Campaign, Case, Site, run_campaign",
    "from ompl_slip.campaign import load_campaign, run_campaign",
    "from ompl_slip.campaign.table import markdown_table",
    "from ompl_slip.drive import drive",
    "from ompl_slip.errors import OmplSlipError",
    "from ompl_slip.lower_bound import lower_bound",
    "from ompl_slip.ompl import seeding",
    "from ompl_slip.ompl.benchmark import plot_benchmark, run_benchmark",
    "from ompl_slip.ompl.benchmark import run_benchmark",
    "from ompl_slip.ompl.benchmark.run import run_benchmark",
    "from ompl_slip.ompl.checker.embedding import verify_ompl_path",
    "from ompl_slip.ompl.embedding import verify_ompl_path",
    "from ompl_slip.ompl.optimizing import optimize_result",
    "from ompl_slip.ompl.planners.sst import SST",
    "from ompl_slip.ompl.planning import seeding",
    "from ompl_slip.ompl.planning.optimizing import optimize_result",
    "from ompl_slip.ompl.sst import SST",
    "from ompl_slip.outputs import atomic_path",
    "from ompl_slip.plan_result import PlanResult",
    "from ompl_slip.plotting import plot_benchmark",
    "from ompl_slip.plotting import plot_campaign",
    "from ompl_slip.plotting import plot_drive",
    "from ompl_slip.plotting import plot_sweep",
    "from ompl_slip.problem import Problem",
    "from ompl_slip.riskmap import risk_map",
    "from ompl_slip.rover import Rover",
    "from ompl_slip.scenarios import load_scenario",
    "from ompl_slip.sweep import RAMP_SLOPE",
    "from ompl_slip.sweep import RunMetrics",
    "from ompl_slip.sweep import alpha_cases, mass_cases, ramp_band, run_sweep",
    "from ompl_slip.synthetic import dem_site",
    "from ompl_slip.terrain_io import load_scenario",
    "from ompl_slip.trajectory import evaluate, simulate",
    "from ompl_slip.truth_world import TruthWorld, looser",
    "from ompl_slip.validation import check_seed",
    "from ompl_slip.path_verification import verify_path",
    "from ompl_slip.riskmap import point_risks",
    "from ompl_slip.robustness import point_cvar",
    "from ompl_slip.ompl.isolation import call_in_fresh_process",
    "from ompl_slip.ompl.planning.isolation import call_in_fresh_process",
    "from ompl_slip.campaign.run import run_fresh",
    "import ompl_slip.step_check",
]


def _run(statement: str) -> subprocess.CompletedProcess:
    code = ("import warnings; warnings.simplefilter('always', DeprecationWarning)\n" + statement)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def _moved(statement: str) -> str | None:
    """The former module path a statement names, or None when it names no moved path."""
    tree = ast.parse(statement).body[0]
    module = tree.module if isinstance(tree, ast.ImportFrom) else tree.names[0].name
    if _compat._new_path(module):
        return module
    if isinstance(tree, ast.ImportFrom):
        for alias in tree.names:
            if module == "ompl_slip" and alias.name in ompl_slip._LAZY:
                continue    # a name the package gives (ompl_slip.robustness is also a function)
            if _compat._new_path(f"{module}.{alias.name}") or (module, alias.name) in _compat.MOVED_NAMES:
                return f"{module}.{alias.name}"
    return None


def test_every_former_statement_imports_and_a_moved_one_warns_naming_its_new_path():
    # one interpreter for all (a fresh one each would take a minute): each statement's warnings
    # are caught around it, and modules imported by an earlier statement are dropped first
    script = [
        "import importlib, sys, warnings, json",
        "out = []",
        f"for st in {FORMER_STATEMENTS!r}:",
        "    for m in [m for m in sys.modules if m.startswith('ompl_slip') and m != 'ompl_slip' and m != 'ompl_slip._compat']:",
        "        del sys.modules[m]",
        "    with warnings.catch_warnings(record=True) as w:",
        "        warnings.simplefilter('always', DeprecationWarning)",
        "        try:",
        "            exec(st, {})",
        "            err = None",
        "        except Exception as e:",
        "            err = type(e).__name__ + ': ' + str(e)",
        "    out.append([st, err, [str(x.message) for x in w if x.category is DeprecationWarning]])",
        "print(json.dumps(out))",
    ]
    proc = subprocess.run([sys.executable, "-c", "\n".join(script)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    import json

    results = json.loads(proc.stdout.strip().splitlines()[-1])
    failed = [(st, err) for st, err, _ in results if err]
    assert not failed, failed
    for st, _, messages in results:
        moved = _moved(st)
        if moved is None:
            assert not any("has moved to" in m for m in messages), (st, messages)
        else:
            assert any(m.startswith(f"{moved} has moved to ompl_slip.") for m in messages), (st, messages)


def test_a_former_module_path_is_the_same_module_as_its_new_one():
    for old, new in _compat.MOVED_MODULES.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            assert importlib.import_module(old) is importlib.import_module(new), old
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        fast = importlib.util.find_spec("ompl_slip.safety.step_check._fast")
        if fast is not None:    # a module under a moved package moves with it
            assert importlib.import_module("ompl_slip.step_check._fast") is importlib.import_module(
                "ompl_slip.safety.step_check._fast")


def test_a_moved_name_resolves_to_the_object_at_its_new_home():
    for (module, name), (new_module, new_name) in _compat.MOVED_NAMES.items():
        with pytest.warns(DeprecationWarning, match=rf"{module}\.{name} has moved to {new_module}\.{new_name}"):
            value = getattr(importlib.import_module(module), name)
        assert value is getattr(importlib.import_module(new_module), new_name)
        importlib.import_module(module).__dict__.pop(name, None)     # the next run warns again


def test_every_target_of_the_table_exists():
    for new in _compat.MOVED_MODULES.values():
        assert importlib.util.find_spec(new) is not None, new
    for package, submodule in _compat.FORWARDS.items():
        assert importlib.util.find_spec(package) and importlib.util.find_spec(submodule), package


def test_no_module_of_the_package_imports_a_former_path():
    root = Path(ompl_slip.__file__).resolve().parent
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            for name in names:
                assert name not in _compat.MOVED_MODULES, f"{path.relative_to(root)} imports {name}"


def test_the_stub_declares_every_public_name_as_the_package_gives_it():
    stub = Path(ompl_slip.__file__).with_suffix(".pyi")
    declared = {}
    tree = ast.parse(stub.read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                declared[alias.asname or alias.name] = (node.module, alias.name)
    stub_all = next(ast.literal_eval(n.value) for n in tree.body
                    if isinstance(n, ast.Assign) and n.targets[0].id == "__all__")
    assert set(declared) == set(ompl_slip.__all__) == set(stub_all) == set(ompl_slip._LAZY)
    for name, (module, attr) in declared.items():
        assert ompl_slip._LAZY[name] == (module, attr), name
        assert getattr(importlib.import_module(module), attr) is ompl_slip.__getattr__(name), name


def test_the_top_level_holds_few_loose_modules():
    # the package tree is its table of contents (issue 31): models, terrain, ground, safety,
    # motion, planning, adaptation, campaign ... are rooms; what stays loose is shared by all
    root = Path(ompl_slip.__file__).resolve().parent
    loose = sorted(p.stem for p in root.glob("*.py") if not p.stem.startswith("_"))
    assert len(loose) <= 12, loose
