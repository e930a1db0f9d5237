"""ompl_slip.campaign.spec: what a campaign is, its validation, the grid of runs (files: test_spec_file.py)."""

from __future__ import annotations


import numpy as np
import pytest

from ompl_slip import ParameterError, PlanningOptions, Problem, Rover, Terrain
from ompl_slip.campaign.spec import Campaign, Case, Site, seeds_text
from ompl_slip.campaign.spec_file import campaign_from_dict
from ompl_slip.errors import ModelDomainError
from ompl_slip.safety.uncertainty import InputUncertainty


def _problems(campaign):
    flat = Terrain.from_heightmap(np.zeros((8, 8)), 1.0)
    return {s.name: Problem(flat, (1.0, 1.0, 0.0), (6.0, 6.0), 0.5) for s in campaign.sites}


def test_grid_seed_by_seed_with_the_cases_parameters():
    """2 sites x 2 masses x 1 alpha x 1 planner = 4 cases, 3 seeds: 12 runs, all first seeds first."""
    c = campaign_from_dict({"scenarios": ["slope15", "crater"], "masses": [20, 80], "alphas": 0.9,
                            "seeds": {"start": 5, "count": 3}, "time_limit": 2})
    runs = c.runs(_problems(c))
    assert c.n_cases == 4 and len(runs) == 12
    assert [r.seed for r in runs] == [5] * 4 + [6] * 4 + [7] * 4
    assert [r.case_index for r in runs[:4]] == [0, 1, 2, 3] and [r.run for r in runs[4:8]] == [1] * 4
    r = runs[1]
    assert (r.site, r.rover.mass, r.risk.alpha, r.planner, r.time_limit) == ("slope15", 80.0, 0.9, "RRT", 2.0)
    assert r.timeout == 2.0 + 60.0                  # time limit + the default margin
    assert r.run_id == "slope15/m80/a0.9/RRT/ideal/t2/s5" and r.case == "slope15 m=80 a=0.9 RRT"
    assert len({x.run_id for x in runs}) == 12


def test_site_needs_one_source_and_seeds_text():
    with pytest.raises(ParameterError, match="exactly one of 'scenario' and 'file'"):
        Site(name="x")
    assert seeds_text(range(0, 10)) == "0..9" and seeds_text([3, 1]) == "3, 1"
    assert Campaign(sites=(Site("s", scenario="slope15"),)).seeds == (0, 1, 2)


def test_a_problem_site_gives_its_problem_and_bases():
    """A site made of a Problem: its terrain, start, goal and tolerance; its rover (with each
    case's mass) and options are the bases; each case's problem is validated once, naming it."""
    flat = Terrain.from_heightmap(np.zeros((8, 8)), 1.0)
    problem = Problem(flat, (1.0, 1.0, 0.3), (6.0, 6.0), 0.7, rover=Rover(track=0.6),
                      options=PlanningOptions(step_size=0.5))
    site = Site("mine", problem=problem)
    c = Campaign(sites=(site,), cases=(Case("a", mass=30.0), Case("b", mass=70.0, propagator="slip")),
                 seeds=(4,))
    assert c.load_sites()["mine"] is problem and site.terrain_file() is None
    a, b = c.runs(c.load_sites())
    assert (a.start, a.goal, a.goal_tolerance, a.case, a.seed) == ((1.0, 1.0, 0.3), (6.0, 6.0), 0.7, "a", 4)
    assert a.rover.track == 0.6 and a.rover.mass == 30.0 and b.rover.mass == 70.0
    assert a.options.step_size == 0.5 and b.propagator == "slip"
    assert a.problem(flat).rover == a.rover
    with pytest.raises(ParameterError, match="a problem site takes no 'goal'"):
        Site("mine", problem=problem, goal=(1.0, 1.0))
    heavy = Campaign(sites=(site,), cases=(Case("too heavy", mass=700.0),), seeds=(0,))
    with pytest.raises(ModelDomainError, match="case 'too heavy': rover mass 700 kg is outside"):
        heavy.runs(heavy.load_sites())


def test_input_errors_go_with_every_run_case_first():
    """A case's declared errors beat the campaign's, which beat the site problem's; each run
    carries them into its problem, its run_id and the table's sigma columns. A per-cell raster is
    refused (it would be shipped with every run)."""
    flat = Terrain.from_heightmap(np.zeros((8, 8)), 1.0)
    site_errors, campaign_errors, case_errors = (InputUncertainty(slope=1.0), InputUncertainty(mass=10.0),
                                                 InputUncertainty(heading=5.0, speed=0.05))
    site = Site("e", problem=Problem(flat, (1.0, 1.0, 0.0), (6.0, 6.0), uncertainty=site_errors))
    a, b = Campaign(sites=(site,), cases=(Case("own", uncertainty=case_errors), Case("inherits")),
                    seeds=(0,)).runs({"e": site.problem})
    assert a.uncertainty == case_errors and b.uncertainty == site_errors
    assert "/u0,5,0,0.05,0,0/s0" in a.run_id and "/u1,0,0,0,0,0/s0" in b.run_id
    cols = a.parameters()
    assert (cols["slope_sigma_deg"], cols["heading_sigma_deg"], cols["mass_sigma_kg"], cols["speed_sigma"]) == \
        (0.0, 5.0, 0.0, 0.05)
    assert a.problem(flat).uncertainty == case_errors
    (c,) = Campaign(sites=(site,), seeds=(0,), uncertainty=campaign_errors).runs({"e": site.problem})
    assert c.uncertainty == campaign_errors
    (exact,) = Campaign(sites=(Site("x", problem=Problem(flat, (1.0, 1.0, 0.0), (6.0, 6.0))),),
                        seeds=(0,)).runs({"x": Problem(flat, (1.0, 1.0, 0.0), (6.0, 6.0))})
    assert exact.uncertainty is None and "/u" not in exact.run_id and exact.parameters()["slope_sigma_deg"] is None
    raster = InputUncertainty(slope=np.ones((8, 8)))
    with pytest.raises(ParameterError, match="case 'r': a campaign's input errors are scalar sigmas"):
        Case("r", uncertainty=raster)


def test_a_site_declares_its_dem_surface(tmp_path):
    """A DEM site's ``surface`` (issue 36) reaches Terrain.load; a bad one names the site."""
    import numpy as np

    from ompl_slip.campaign.spec import Site
    from ompl_slip.errors import ParameterError
    from ompl_slip.pose import Pose

    path = tmp_path / "z.npy"
    np.save(path, np.zeros((12, 12)))
    site = Site(name="flat", file=str(path), start=Pose(1.0, 1.0, 0.0), goal=(4.0, 4.0), cell_size=0.5, surface="sw-ne")
    assert site.load().terrain.surface == "sw-ne"
    assert site.terrain_key() != Site(name="flat", file=str(path), start=Pose(1.0, 1.0, 0.0), goal=(4.0, 4.0),
                                      cell_size=0.5).terrain_key()
    with pytest.raises(ParameterError, match="site 'flat' surface: expected one of any, bilinear, sw-ne, nw-se"):
        Site(name="flat", file=str(path), start=Pose(1.0, 1.0, 0.0), goal=(4.0, 4.0), surface="diag")
