"""The paper's figures reproduce from one call each (quick: coarse and short, a smoke test
of the whole path: runs, cache, CSV, PNG)."""

from __future__ import annotations

import pandas as pd
import pytest

from evolver_wrap.reproduce import reproduce


@pytest.fixture(scope="module")
def quick_figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    files = reproduce(["fig3", "fig4", "fig5", "fig6"], out, quick=True)
    # later calls rewrite timing.csv: keep the first one's
    (out / "timing-first.csv").write_text((out / "timing.csv").read_text())
    return out, files


@pytest.mark.evolver
def test_every_figure_writes_png_and_csv(quick_figures):
    out, files = quick_figures
    for n in ("fig3", "fig4", "fig5", "fig6"):
        png, csv = out / n / f"{n}.png", out / n / f"{n}.csv"
        assert png in files and csv in files
        assert png.stat().st_size > 10_000
        assert len(pd.read_csv(csv)) > 10


@pytest.mark.evolver
def test_figures_share_runs_and_second_call_runs_nothing(quick_figures):
    out, _ = quick_figures
    runs = sorted(p.name for p in (out / "runs-quick").iterdir() if p.is_dir())
    # dry + 3 liquid fractions + 4 other contact angles + 3 other lens sizes
    assert len(runs) == 11, runs
    before = {p: p.stat().st_mtime for p in (out / "runs-quick").glob("*/summary.json")}
    reproduce(["fig4"], out, quick=True)
    after = {p: p.stat().st_mtime for p in (out / "runs-quick").glob("*/summary.json")}
    assert before == after


@pytest.mark.evolver
def test_fig4_trend_wet_lens_starts_higher(quick_figures):
    out, _ = quick_figures
    t = pd.read_csv(out / "fig4" / "fig4.csv")
    first = t[t["t"] == 0].set_index("case")["height"]
    assert first["dry"] < first["A_PB/A_b = 0.005"] < first["A_PB/A_b = 0.01"] \
        < first["A_PB/A_b = 0.02"]


@pytest.mark.evolver
def test_one_pool_records_the_time_of_each_figure(quick_figures):
    out, files = quick_figures
    timing = pd.read_csv(out / "timing-first.csv").set_index("figure")
    assert out / "timing.csv" in files
    assert list(timing.index) == ["fig3", "fig4", "fig5", "fig6", "all"]
    # fig4 shares its dry and 0.01 runs with fig3: only its other two are its own jobs
    assert timing.loc["fig3", "jobs"] == 2 and timing.loc["fig4", "jobs"] == 2
    assert timing.loc["all", "jobs"] == 11
    assert (timing["cpu_s"] > 0).all() and (timing["ready_s"] <= timing.loc["all", "ready_s"]).all()


def test_plan_holds_every_run_and_search_once(tmp_path):
    from evolver_wrap.reproduce import FIGURES, plan

    jobs = plan(list(FIGURES), tmp_path)
    keys = [j.key for j in jobs]
    assert len(keys) == len(set(keys))
    searches = [j for j in jobs if j.kind == "search"]
    # 16 fold searches (4 sizes x dry + 3 liquid fractions); Fig. 7 takes the 0.01 ones
    assert len(searches) == 16
    assert sum(j.figure == "fig7" for j in searches) == 4
    assert jobs[0].kind == "search"  # longest first
    assert all(j.search["method"] == "fold" and "theory" not in str(j.search) for j in searches)
