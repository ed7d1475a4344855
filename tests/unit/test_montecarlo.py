"""Monte Carlo of the closed loop (reentry.montecarlo): a few dispersed runs of the
glider land on the destination, the same seed gives the same runs (whatever the number of
workers), the JSON has its keys, the PNG is a PNG.

Kept fast: the sim at 10 Hz (as tests/system/test_guidance_loop.py) and a command every
10 s of sim time instead of 2 s; four runs take ~3 s.
"""

import argparse
import io
import json
import math
import subprocess

import matplotlib.image
import numpy as np
import pytest

from guidance_node.cli import dumps
from reentry import montecarlo as mc
from reentry import montecarlo_cli
from simnode.scenario import load
from tests.conftest import BIN

SCENARIO = "etkin-glider-earth"
RUNS, SEED, PERIOD_S, RATE_HZ = 4, 1, 10.0, 10.0


@pytest.fixture(scope="module")
def scenario():
    return load(SCENARIO).with_rate(RATE_HZ)


@pytest.fixture(scope="module")
def result(scenario):
    return mc.run(scenario, RUNS, SEED, PERIOD_S)


def _physics(rows):
    """The rows without their wall-clock figures."""
    return [{k: v for k, v in r.items() if k != "timing"} for r in rows]


def test_dispersed_runs_land_on_the_destination(result):
    rows = result["runs"]
    assert [r["run"] for r in rows] == list(range(RUNS))
    for r in rows:
        assert r["outcome"] == "landed", r
        assert r["miss_m"] < 5000.0, r
        assert r["limits_exceeded"] == {}, r
        assert r["guidance"]["errors"] == 0 and r["guidance"]["cycles"] > 50
        assert math.isclose(
            math.hypot(r["east_km"], r["north_km"]), r["miss_m"] / 1000.0, rel_tol=0.02
        )
    sm = result["summary"]
    assert sm["outcomes"] == {"landed": RUNS}
    assert sm["within_target"] == RUNS and sm["p95_within_target"]
    assert sm["miss_m"]["p50"] <= sm["miss_m"]["p95"] <= sm["miss_m"]["max"] < 5000.0
    assert sm["peak_load_g"]["max"] == max(r["peak_load_g"] for r in rows)
    assert sm["limits_exceeded"] == 0


def test_the_runs_are_dispersed_and_guidance_estimates_the_density(result):
    for r in result["runs"]:
        d = r["dispersion"]
        assert 0.7 <= d["density_factor"] <= 1.3
        assert abs(d["fpa_delta_deg"]) <= 0.2 and abs(d["alpha_bias_deg"]) <= 1.0
        assert 0.0 <= d["wind_mps"] <= 50.0 and 0.0 <= d["wind_from_deg"] < 360.0
        assert d["entry_fpa_deg"] == pytest.approx(-3.0 + d["fpa_delta_deg"])
        # told nothing, the predictor's estimate moved from 1 toward the truth (the α bias
        # and the wind are in the sensed drag too, so not onto it)
        assert r["guidance"]["density_estimate"] != 1.0
        assert abs(r["guidance"]["density_estimate"] - d["density_factor"]) < 0.35
    assert len({r["landing_lat_deg"] for r in result["runs"]}) == RUNS


def test_same_seed_same_runs(scenario, result):
    """(Across worker counts and chunk sizes on Dask: tests/system/test_campaign.py.)"""
    again = mc.run(scenario, RUNS, SEED, PERIOD_S)
    assert again["workers"] == 1
    assert _physics(again["runs"]) == _physics(result["runs"])
    assert again["summary"] == result["summary"]


def test_the_draws_are_five_numbers_a_run_in_run_order():
    """`draw` as it was written first, run by run, five numbers each: the README's
    100-run tables were drawn so, and hold."""

    def by_run(n, seed):
        rng = np.random.Generator(np.random.PCG64(seed))
        out = []
        for i in range(n):
            u = rng.random(5)
            out.append(
                mc.Dispersion(
                    i,
                    float(0.7 + (1.3 - 0.7) * u[0]),
                    float(0.2 * (2.0 * u[1] - 1.0)),
                    float(1.0 * (2.0 * u[2] - 1.0)),
                    float(50.0 * u[3]),
                    float(360.0 * u[4]),
                )
            )
        return out

    for seed in (0, 1, 7, 2**40 + 3):
        assert mc.draw(3000, seed) == by_run(3000, seed)


def test_dispersions_from_the_seed():
    a, b = mc.draw(50, 7), mc.draw(50, 7)
    assert a == b
    c = mc.draw(50, 8)
    assert all(x != y for x, y in zip(a, c))
    assert mc.draw(5, 7) == a[:5]  # run i depends on the seed and i only
    d = np.array(
        [
            [x.density_factor, x.fpa_delta_deg, x.alpha_bias_deg, x.wind_mps, x.wind_from_deg]
            for x in mc.draw(2000, 3)
        ]
    )
    lo, hi = d.min(axis=0), d.max(axis=0)
    assert 0.7 <= lo[0] < 0.72 and 1.28 < hi[0] <= 1.3
    assert -0.2 <= lo[1] < -0.19 and 0.19 < hi[1] <= 0.2
    assert -1.0 <= lo[2] < -0.98 and 0.98 < hi[2] <= 1.0
    assert 0.0 <= lo[3] < 1.0 and 49.0 < hi[3] <= 50.0
    assert 0.0 <= lo[4] < 5.0 and 355.0 < hi[4] < 360.0


def test_truth_and_guidance_views(scenario):
    """The truth flies the dispersions; guidance neither knows the density and wind nor
    sees the α bias (its states say α = what it commanded)."""
    d = mc.Dispersion(0, 1.25, -0.15, 0.8, 40.0, 120.0)
    t = mc.truth_scenario(scenario, d)
    assert (t.model.density_factor, t.model.wind_mps, t.model.wind_from_deg) == (1.25, 40.0, 120.0)
    assert t.start.fpa_deg == pytest.approx(scenario.start.fpa_deg - 0.15)
    assert scenario.model.density_factor == 1.0 and scenario.start.fpa_deg == -3.0

    seen = []

    class Enough(Exception):
        pass

    def on_cycle(st, s):
        seen.append((st.alpha_deg, st.alpha_cmd_deg, st.t_ns, s.alpha_deg, s.density_factor))
        if len(seen) == 4:
            raise Enough

    with pytest.raises(Enough):
        mc.fly(scenario, d, 2.0, on_cycle=on_cycle)
    assert seen[0][0] == pytest.approx(scenario.alpha_deg)  # starts at rest, biased
    for prev, cur in zip(seen, seen[1:]):
        assert cur[1] == pytest.approx(prev[3], abs=1e-9)  # command seen unbiased
        assert cur[2] - prev[2] == 2_000_000_000  # every 2 s of sim time


def test_json_keys_and_png(result, tmp_path):
    out = json.loads(json.dumps(result))
    assert {
        "scenario",
        "mode",
        "seed",
        "n_runs",
        "guidance_period_s",
        "rate_hz",
        "every_steps",
        "destination",
        "dispersions",
        "summary",
        "runs",
        "workers",
        "wall_s",
    } <= set(out)
    assert out["mode"] == "wingrove" and out["n_runs"] == RUNS and out["seed"] == SEED
    assert out["guidance_period_s"] == PERIOD_S and out["every_steps"] == 100
    assert {"p50", "p95", "max"} <= set(out["summary"]["miss_m"])
    assert {"p50", "max"} <= set(out["summary"]["peak_load_g"])
    assert {"limits_exceeded", "outcomes", "within_target"} <= set(out["summary"])
    assert {
        "run",
        "dispersion",
        "outcome",
        "miss_m",
        "east_km",
        "north_km",
        "peak_load_g",
        "limits_exceeded",
        "guidance",
        "timing",
    } <= set(out["runs"][0])
    assert set(out["runs"][0]["dispersion"]) == {
        "density_factor",
        "fpa_delta_deg",
        "alpha_bias_deg",
        "wind_mps",
        "wind_from_deg",
        "entry_fpa_deg",
    }
    png = tmp_path / "mc.png"
    mc.draw_png(result, str(png))
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    img = matplotlib.image.imread(str(png))
    assert img.shape[0] > 400 and img.shape[1] > 400


def _args(*argv):
    """The command's arguments, on a LocalCluster of one worker (these are a run or two)."""
    ap = argparse.ArgumentParser()
    montecarlo_cli.add_args(ap)
    return ap.parse_args([*argv, "--workers", "1"])


def test_cli(tmp_path, capsys):
    png = tmp_path / "cli.png"
    code = montecarlo_cli.main(
        _args(
            SCENARIO,
            "--runs",
            "1",
            "--seed",
            "3",
            "--json",
            "--png",
            str(png),
            "--guidance-period-s",
            "10",
            "--rate-hz",
            "10",
            "--no-progress",
        )
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["n_runs"] == 1 and out["runs"][0]["outcome"] == "landed"
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert (
        montecarlo_cli.main(
            _args(
                SCENARIO,
                "--runs",
                "1",
                "--mode",
                "predictor-corrector",
                "--json",
                "--guidance-period-s",
                "10",
                "--rate-hz",
                "10",
                "--no-progress",
            )
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["mode"] == "predictor-corrector"
    assert out["runs"][0]["guidance"]["steer_mode"] == "predictor_corrector"
    assert montecarlo_cli.main(_args(SCENARIO, "--runs", "0")) == 2
    with pytest.raises(SystemExit):
        _args(SCENARIO, "--runs", "3", "--mode", "nonsense")


def test_nominal_closed_loop(scenario):
    """No dispersion, a command every 2 s as the node in lockstep: lands on the destination
    (over the bus the same run measured 2.136 m, the identical summary)."""
    r = mc.fly(scenario, None, 2.0)
    assert r["outcome"] == "landed" and r["miss_m"] < 10.0
    assert r["limits_exceeded"] == {} and r["guidance"]["errors"] == 0
    # 1 but for the α-bias estimate from finite-differenced states (2e-6 measured)
    assert r["guidance"]["density_estimate"] == pytest.approx(1.0, abs=1e-5)
    assert r["guidance"]["steer_mode"] == "alpha_bank"


# --------------------------------------------------------------------------- no destination


def _strict(text: str):
    """JSON as a strict parser reads it: NaN and Infinity are not JSON."""

    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_without_a_destination_each_run_holds_the_trim():
    """utia-transition has no destination: a nominal run is `reentry trajectory`'s flight
    of the scenario's trim (the same Simulation, the trim held from the start)."""
    from simnode.sim.trajectory import fly

    sc = load("utia-transition").with_rate(RATE_HZ)
    assert sc.destination is None
    r = mc.fly(sc, None)
    s, _ = fly(sc)
    assert (r["landing_lat_deg"], r["landing_lon_deg"]) == (
        s["landing_lat_deg"],
        s["landing_lon_deg"],
    )
    assert r["peak_load_g"] == s["peak_load_g"] and r["outcome"] == "landed"
    assert r["miss_m"] is None and r["destination_inside"] is None and r["reach"] is None
    assert r["guidance"]["cycles"] == 0 and r["guidance"]["last_reason"] == "no_destination"
    # along the nominal ground track (east along the equator): the flight's range
    assert r["downrange_m"] == pytest.approx(s["range_m"], rel=1e-9)
    assert abs(r["crossrange_m"]) < 1.0


def test_without_a_destination_the_summary_is_the_landing_dispersion():
    sc = load("ballistic-plunge").with_rate(RATE_HZ)
    res = mc.run(sc, 3, 0)
    rows = res["runs"]
    assert res["destination"] is None
    assert [r["dispersion"]["density_factor"] for r in rows] == [
        d.density_factor for d in mc.draw(3, 0)
    ]  # the same draws
    sm = res["summary"]
    assert "miss_m" not in sm and sm["outcomes"] == {"landed": 3}
    # Fig. 7's ~160 g, over the 10 g limit in every run
    assert sm["limits_exceeded"] == 3 and sm["limits"] == {"load_g": 3}
    assert sm["peak_load_g"]["max"] == max(r["peak_load_g"] for r in rows) > 150.0
    a = np.array([r["downrange_m"] for r in rows])
    c = np.array([r["crossrange_m"] for r in rows])
    ld = sm["landing"]
    assert ld["runs"] == 3
    assert ld["downrange_rms_m"] == pytest.approx(np.std(a), rel=1e-12)
    assert ld["crossrange_rms_m"] == pytest.approx(np.std(c), rel=1e-12)
    assert ld["max_from_mean_m"] == pytest.approx(
        np.max(np.hypot(a - a.mean(), c - c.mean())), rel=1e-12
    )
    # the dispersions move a vertical plunge by metres to a few hundred metres
    assert 1.0 < ld["max_from_mean_m"] < 2000.0
    assert ld["mean_lat_deg"] == pytest.approx(
        np.mean([r["landing_lat_deg"] for r in rows]), abs=1e-6
    )
    # the map: crossrange / downrange about the mean, the ellipses of the three landings,
    # no requirement circle (nothing to miss)
    fig = mc.build_figure(res, "density")
    texts = [t.get_text() for t in fig.findobj(lambda o: hasattr(o, "get_text"))]
    assert "mean landing point" in texts and "2σ (86 %)" in texts
    assert not any(t.startswith("requirement") for t in texts)
    panel = fig.axes[0]
    assert panel.get_xlabel() == (
        "crossrange from the mean landing point (km, + right of the ground track)"
    )
    assert panel.get_ylabel() == "downrange from the mean landing point (km)"
    assert "over the load limit (3)" in texts  # the 160 g of every run, ringed
    one, two = mc.landing_ellipses(mc._plot_xy_km(res))
    assert (one.center_x_km, one.center_y_km) == pytest.approx((0.0, 0.0), abs=1e-9)
    # the panel holds the outer ellipse whole (it reaches beyond the three points)
    (x0, x1), (y0, y1) = panel.get_xlim(), panel.get_ylim()
    x, y = two.outline_km()
    assert x0 < x.min() and x.max() < x1 and y0 < y.min() and y.max() < y1


def test_cli_without_a_destination(tmp_path, capsys):
    png = tmp_path / "nodest.png"
    assert (
        montecarlo_cli.main(
            _args(
                "ballistic-plunge",
                "--runs",
                "2",
                "--rate-hz",
                "10",
                "--json",
                "--png",
                str(png),
                "--no-progress",
            )
        )
        == 0
    )
    out = _strict(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["destination"] is None and out["n_runs"] == 2
    assert out["summary"]["landing"]["runs"] == 2
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert (
        montecarlo_cli.main(
            _args("ballistic-plunge", "--runs", "2", "--rate-hz", "10", "--no-progress")
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "landing dispersion  2 run(s) down" in text and "downrange RMS" in text


def _broken_row(run, dest: bool):
    """A run the physics ended as numerical_error: its landing and miss not numbers."""
    nan = math.nan
    disp = {
        **{k: v for k, v in mc.Dispersion.nominal().__dict__.items() if k != "run"},
        "entry_fpa_deg": -3.0,
    }
    return {
        "run": run,
        "dispersion": disp,
        "outcome": "numerical_error",
        "miss_m": nan if dest else None,
        "east_km": nan if dest else None,
        "north_km": nan if dest else None,
        "downrange_m": None,
        "crossrange_m": None,
        "landing_lat_deg": nan,
        "landing_lon_deg": nan,
        "peak_load_g": nan,
        "peak_heat_rate_wpm2": nan,
        "limits_exceeded": {},
        "time_of_flight_s": 12.0,
        "destination_inside": True if dest else None,
        "reach": None,
        "guidance": {"errors": 1},
        "timing": {},
    }


def test_a_numerical_error_is_counted_not_fatal(result, tmp_path, capsys, monkeypatch):
    # with a destination: among the glider's runs
    rows = result["runs"] + [_broken_row(RUNS, True)]
    sm = mc.summarize(rows)
    assert sm["outcomes"] == {"landed": RUNS, "numerical_error": 1}
    assert sm["within_target"] == RUNS and sm["miss_m"]["max"] == math.inf
    assert sm["peak_load_g"]["max"] == max(r["peak_load_g"] for r in result["runs"])
    res = {**result, "runs": rows, "n_runs": RUNS + 1, "summary": sm}
    d = _strict(dumps(res))
    assert d["summary"]["miss_m"]["max"] is None and d["runs"][-1]["miss_m"] is None
    mc._print(res)
    assert "numerical_error 1" in capsys.readouterr().out
    mc.draw_png(res, str(tmp_path / "broken.png"))
    title = mc.build_figure(res, "wind").axes[0].get_title()
    assert title == f"{RUNS} of {RUNS + 1} runs (1 without a landing point)"
    # without one: the physics' outcome through Simulation.summary(), as the sim gives it
    from simnode.sim.simulation import Simulation

    real = Simulation.summary

    def summary(self):
        s = real(self)
        return {
            **s,
            "outcome": "numerical_error",
            "landing_lat_deg": math.nan,
            "landing_lon_deg": math.nan,
        }

    monkeypatch.setattr(Simulation, "summary", summary)
    res = mc.run(load("ballistic-plunge").with_rate(RATE_HZ), 2, 0)
    sm = res["summary"]
    assert sm["outcomes"] == {"numerical_error": 2} and sm["landing"]["runs"] == 0
    assert sm["landing"]["max_from_mean_m"] is None
    _strict(dumps(res))
    mc._print_landings(res)
    assert "no run came down" in capsys.readouterr().out
    mc.draw_png(res, str(tmp_path / "broken2.png"))
    assert mc.build_figure(res).axes[0].get_title() == "none of the 2 runs has a landing point"


# --------------------------------------------------------------------------- the map


def _rot(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s], [s, c]])


def test_the_ellipse_of_a_known_covariance():
    """Semi-axes k·sqrt(eigenvalues) along the eigenvectors: a covariance of σ 3 km along
    30° and 1 km across it gives the k-σ ellipse 3k by k km, area π·3k² km², every point of
    its outline at Mahalanobis distance k."""
    cov = _rot(30.0) @ np.diag([9.0, 1.0]) @ _rot(30.0).T
    for k in (1.0, 2.0):
        e = mc.sigma_ellipse(cov, k, (4.0, -2.0))
        assert (e.semi_major_km, e.semi_minor_km) == pytest.approx((3.0 * k, k), rel=1e-12)
        assert e.major_axis_deg == pytest.approx(30.0, abs=1e-9)
        assert e.area_km2 == pytest.approx(math.pi * 3.0 * k * k, rel=1e-12)
        x, y = e.outline_km()
        d = np.stack([x - 4.0, y + 2.0])
        assert np.einsum("in,ij,jn->n", d, np.linalg.inv(cov), d) == pytest.approx(k * k)
    # the major axis along y: 90°, not -90°; a sample on a line: no minor axis
    assert mc.sigma_ellipse(np.diag([1.0, 4.0]), 1.0).major_axis_deg == pytest.approx(90.0)
    line = mc.sigma_ellipse([[1.0, 1.0], [1.0, 1.0]], 2.0)
    assert line.semi_minor_km == pytest.approx(0.0, abs=1e-7)
    assert line.semi_major_km == pytest.approx(2.0 * math.sqrt(2.0))
    for bad in ([[1.0, 0.5], [0.0, 1.0]], [[math.nan, 0.0], [0.0, 1.0]], [1.0, 2.0]):
        with pytest.raises(ValueError, match="symmetric 2×2"):
            mc.sigma_ellipse(bad, 1.0)


def test_the_ellipses_hold_what_a_2d_normal_puts_in_them():
    """1σ: 39.3 %, 2σ: 86.5 % (1 − exp(−k²/2)), and a sample of a 2-D normal falls inside
    the ellipses of its own sample covariance in those shares."""
    assert mc.normal_2d_within(1.0) == pytest.approx(0.3935, abs=1e-4)
    assert mc.normal_2d_within(2.0) == pytest.approx(0.8647, abs=1e-4)
    rng = np.random.default_rng(5)
    cov = _rot(-50.0) @ np.diag([0.25, 0.01]) @ _rot(-50.0).T
    xy = rng.multivariate_normal([1.0, -0.5], cov, 20000)
    pts = [({"outcome": "landed"}, x, y) for x, y in xy]
    one, two = mc.landing_ellipses(pts)
    assert (one.center_x_km, one.center_y_km) == pytest.approx((1.0, -0.5), abs=0.01)
    assert two.semi_major_km == pytest.approx(2.0 * 0.5, rel=0.02)
    assert two.semi_minor_km == pytest.approx(2.0 * 0.1, rel=0.02)
    for e in (one, two):
        share = mc._within_sigma(pts, e, e.k_sigma).mean()
        assert share == pytest.approx(e.probability, abs=0.01)
    # only landings count, and three at least
    assert mc.landing_ellipses(pts[:2]) == []
    skipped = [({"outcome": "skipped_out"}, x, y) for _, x, y in pts[:50]]
    assert mc.landing_ellipses(skipped) == []


def _boxes_overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _point_colors_in_png(png, colors) -> int:
    """How many of the points' RGB colours are among the PNG's pixels (±1/255)."""
    rgb = (matplotlib.image.imread(str(png))[..., :3] * 255.0).round().astype(int)
    have = np.unique((rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2])
    found = 0
    for c in colors:
        r, g, b = np.round(np.array(c[:3]) * 255.0).astype(int)
        near = [((r + i) << 16) | ((g + j) << 8) | (b + k) for i, j, k in np.ndindex(3, 3, 3)]
        found += bool(np.isin(np.array(near) - ((1 << 16) | (1 << 8) | 1), have).any())
    return found


@pytest.mark.parametrize("color_by", mc.COLOR_BY_CHOICES)
def test_the_map_for_each_color_by(result, tmp_path, color_by):
    """Two panels side by side (the glider's landings are tens of metres apart in a 5 km
    circle), nothing of one over the other or under the legend, a unit on every axis, the
    requirement and the ellipses named, the colour bar naming the dispersion; the PNG, read
    back, has the points in their colours."""
    fig = mc.build_figure(result, color_by)
    fig.draw_without_rendering()
    texts = [t.get_text() for t in fig.findobj(lambda o: hasattr(o, "get_text"))]
    assert "requirement: 5 km (miss p95 target)" in texts
    assert "1σ ellipse (39 % of a 2-D normal)" in texts and "2σ (86 %)" in texts
    assert f"the ellipses: from the sample covariance of the {RUNS} landings" in texts
    panels = [a for a in fig.axes if a.get_label() != "<colorbar>"]
    bars = [a for a in fig.axes if a.get_label() == "<colorbar>"]
    assert len(panels) == 2 and panels[1].get_title().startswith("close-up")
    for a in panels:
        assert a.get_xlabel() == "east of the destination (km)"
        assert a.get_ylabel() == "north of the destination (km)"
    if color_by == "outcome":
        assert bars == []
    else:
        assert [b.get_ylabel() for b in bars] == [mc.COLOR_BY[color_by].label]
        assert "(" in bars[0].get_ylabel() and bars[0].get_ylabel().endswith(")")
    boxes = [a.get_tightbbox() for a in fig.axes] + [fig.legends[0].get_window_extent()]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not _boxes_overlap(a, b), (a, b)
    # the close-up holds every landing, the overview every point
    pts = mc._plot_xy_km(result)
    for a in panels:
        (x0, x1), (y0, y1) = a.get_xlim(), a.get_ylim()
        assert all(x0 < x < x1 and y0 < y < y1 for _, x, y in pts)
    png = tmp_path / f"mc-{color_by}.png"
    mc.draw_png(result, str(png), color_by)
    img = matplotlib.image.imread(str(png))
    w_in, h_in = fig.get_size_inches()
    assert img.shape[:2] == (round(h_in * 100), round(w_in * 100))
    colors, _ = mc._point_colors(result, pts, color_by)
    assert len({c for c in colors}) == (1 if color_by == "outcome" else RUNS)
    assert _point_colors_in_png(png, colors) == len(colors)


def test_a_spread_wider_than_the_circle_has_one_panel(result):
    """Landings spread over tens of km need no close-up: one panel, still its ellipses."""
    runs = [
        {**r, "east_km": 20.0 * (i - 1.5), "north_km": 7.0 * (-1) ** i}
        for i, r in enumerate(result["runs"])
    ]
    fig = mc.build_figure({**result, "runs": runs}, "wind")
    panels = [a for a in fig.axes if a.get_label() != "<colorbar>"]
    assert len(panels) == 1 and panels[0].get_title() == f"all {RUNS} runs"
    assert panels[0].get_xlim()[1] > 30.0
    with pytest.raises(ValueError, match="color_by 'bogus'"):
        mc.build_figure(result, "bogus")


def test_color_by_through_the_cli(tmp_path):
    """The real command: a wrong --color-by is argparse's one error line and exit 2;
    --color-by without --png says so; a good one writes the PNG."""

    def reentry(*argv):
        return subprocess.run(
            [BIN, "montecarlo", SCENARIO, "--runs", "1", *argv],
            capture_output=True,
            text=True,
            timeout=300,
        )

    r = reentry("--color-by", "bogus", "--png", str(tmp_path / "x.png"))
    errors = [ln for ln in r.stderr.splitlines() if "error:" in ln]
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(errors) == 1 and errors[0] == r.stderr.splitlines()[-1]
    assert "--color-by" in errors[0] and "'bogus'" in errors[0]
    assert all(f"'{c}'" in errors[0] for c in mc.COLOR_BY_CHOICES)
    assert not (tmp_path / "x.png").exists()
    r = reentry("--color-by", "wind")
    assert r.returncode == 2
    assert r.stderr.splitlines() == [
        "reentry: --color-by wind: colours the --png map; give --png OUT too"
    ]
    png = tmp_path / "fpa.png"
    r = reentry(
        "--color-by",
        "fpa",
        "--png",
        str(png),
        "--rate-hz",
        "10",
        "--guidance-period-s",
        "10",
        "--no-progress",
    )
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_progress_line_is_whole_when_ctrl_c_comes_after_it():
    """Off a terminal each progress line goes out with its newline in one write: a Ctrl-C
    (KeyboardInterrupt) that comes right after it leaves no line open for the
    interruption's message to be glued onto."""

    class Interrupted(io.StringIO):
        def write(self, s):
            if self.tell() > 0:  # the signal lands after the first write
                raise KeyboardInterrupt
            return super().write(s)

    stream = Interrupted()
    bar = mc.Progress(10, stream=stream)
    try:
        bar.advance({"miss_m": 100.0})
    except KeyboardInterrupt:
        pass
    text = stream.getvalue()
    assert text.startswith("montecarlo: 1/10 runs") and text.endswith("\n"), repr(text)
