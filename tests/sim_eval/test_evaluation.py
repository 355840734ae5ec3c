"""The tests that ask the memory, table 7.3 and 7.4, ``sim run`` / ``sim report`` (thesis 7.1)."""

import pytest

from memory_builder.designator import Designator
from queries import Completion, Distribution, SuccessEstimate, parse_designator
from robot_memory_cli.main import main
from sim_eval.csv_files import read_csv
from sim_eval.report import format_statistics
from sim_eval.sampling import SampledObject, location_designator
from sim_eval.statistics import PAIRED, POOLED, PREDICTION, THESIS_TABLE_7_3, Statistic, interval, summarise, table_7_3
from sim_eval.strategies import same_location, theoretical, tries_until
from sim_eval.tables import THESIS_TABLES
from sim_eval.timing import measure

# runs the pybullet kitchen, and reads the shared sim run (in one worker: conftest.py)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sim-run")]

LOCATIONS = [loc.name for loc in THESIS_TABLES.locations]


@pytest.fixture(scope="module")
def cli_run(sim_run):
    """The first seed's run (of the shared ``sim run``, conftest.py)."""
    return sim_run / "seed-0"


def test_every_seed_is_a_whole_run_with_its_own_kitchens(sim_run):
    assert sorted(p.name for p in sim_run.iterdir() if p.is_dir()) == ["seed-0", "seed-1"]
    first, second = (read_csv(sim_run / f"seed-{s}" / "informed.csv") for s in (0, 1))
    assert len(first) == len(second) == 6  # a test kitchen and an estimate kitchen of three objects
    assert [(r["type"], r["x"]) for r in first] != [(r["type"], r["x"]) for r in second]
    assert (sim_run / "seed-1" / "memory" / "memory.mln").exists()
    assert not (sim_run / "seed-1" / "table74.csv").exists()  # table 7.4 is measured on the first seed
    assert (sim_run / "reliability.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_two_kitchen_run_writes_every_csv(cli_run, sim_run):
    out = cli_run
    informed = read_csv(out / "informed.csv")
    mln, theory = read_csv(out / "mln.csv"), read_csv(out / "theory.csv")
    assert len(mln) == len(theory) == 3
    assert [(r["kitchen"], r["object"]) for r in theory] == [(r["kitchen"], r["object"]) for r in informed[:3]]
    for row in mln:
        assert int(row["tries"]) >= 1 and row["success"] in ("0", "1")
        assert any(k.startswith("DUMMY-KEY") for k in parse_designator(row["designator"]).keys())  # noqa: SIM118 -- a designator, not a dict
    for row in theory:
        assert 0.0 <= float(row["estimated_success"]) <= 1.0
        assert row["naive_success"] == "1"
        assert int(row["naive_tries"]) == LOCATIONS.index(row["location"]) + 1
        assert row["type_rank"] == "" or 1 <= int(row["type_rank"]) <= int(row["types_expected"])
    assert not (out / "theory" / "test-00" / "log.owl").exists()  # no plans ran
    assert (out / "mln" / "test-00" / "log.owl").exists()
    assert (sim_run / "statistics.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_statistics_csv_has_table_7_3_over_the_seeds(sim_run):
    rows = read_csv(sim_run / "statistics.csv")
    table = rows[: len(THESIS_TABLE_7_3)]
    assert [(r["section"], r["metric"]) for r in table] == list(THESIS_TABLE_7_3)
    assert [r["thesis"] for r in table][:5] == ["62", "64", "78", "98", "3.16"]
    shares = []
    for seed in (0, 1):
        informed = read_csv(sim_run / f"seed-{seed}" / "informed.csv")
        shares.append(100 * sum(int(r["success"]) for r in informed) / len(informed))
    first = table[0]
    assert float(first["mean"]) == pytest.approx(sum(shares) / 2, abs=1e-4)
    assert (first["seeds"], first["objects"]) == ("2", "12")
    estimated = {r["metric"]: r for r in table}["Average estimated success rate (%)"]
    assert estimated["objects"] == "12"  # the theory and the estimate kitchens' objects
    ranked = {r["metric"]: r for r in table}["Successfully guessed objects for a location (%)"]
    assert ranked["objects"] == "6"  # the theoretical test's only
    assert float(first["ci_low"]) <= float(first["mean"]) <= float(first["ci_high"])
    assert table[-1]["mean"] == "" and table[-1]["thesis"] == ""  # naive in theory never fails
    beyond = [r["metric"] for r in rows[len(THESIS_TABLE_7_3) :] if r["section"] == PREDICTION]
    paired = [r for r in rows if r["section"] == PAIRED]
    assert all(r["section"] in (PREDICTION, POOLED, PAIRED) for r in rows[len(THESIS_TABLE_7_3) :])
    assert "Brier score: memory" in beyond and "Designator-only ceiling, leave-one-out (%)" in beyond
    assert any("decision tree" in m for m in beyond) and any("majority class" in m for m in beyond)
    assert "Brier score: frequency per location" in beyond
    for r in rows:  # intervals stay within what the statistic can be
        if r["ci_low"] != "" and r["section"] != PAIRED:
            assert float(r["ci_low"]) >= 0 and ("(%)" not in r["metric"] or float(r["ci_high"]) <= 100), r
    # memory - baseline on the same six objects, for every baseline and measure
    assert {r["metric"] for r in paired} >= {
        "Brier score: memory - frequency per location",
        "Correctly guessed success at 0.5 (%): memory - majority class",
        "Calibration error (10 bins): memory - decision tree",
    }
    brier = {r["metric"]: r for r in paired}["Brier score: memory - frequency per location"]
    means = {r["metric"]: float(r["mean"]) for r in rows if r["section"] == PREDICTION and r["mean"] != ""}
    pooled = {r["metric"]: float(r["mean"]) for r in rows if r["section"] == POOLED}
    assert brier["objects"] == "12" and float(brier["ci_low"]) <= float(brier["mean"]) <= float(brier["ci_high"])
    # six objects a seed: the pooled Brier scores are the seeds' means, and the difference is theirs
    for name in ("memory", "frequency per location"):
        assert pooled[f"Brier score: {name}"] == pytest.approx(means[f"Brier score: {name}"], abs=2e-4)
    expected = means["Brier score: memory"] - means["Brier score: frequency per location"]
    assert float(brier["mean"]) == pytest.approx(expected, abs=2e-4)


def test_table_7_4(cli_run):
    rows = read_csv(cli_run / "table74.csv")
    assert [(r["goal_perform"], r["method"]) for r in rows] == [
        ("0", "FastExact"),
        ("0", "EnumerationAsk"),
        ("1", "FastExact"),
        ("1", "EnumerationAsk"),
    ]
    without, with_perform = int(rows[0]["formulas"]), int(rows[2]["formulas"])
    assert without < with_perform  # the goal-perform nodes add formulas
    assert [r["thesis_formulas"] for r in rows] == ["547", "547", "5169", "5169"]
    assert (cli_run / "memory-perform" / "memory.mln").exists()
    done = [r for r in rows if r["status"] == "ok"]
    # FastExact finishes on this small memory; a test that every timeout passed would check nothing
    assert {r["method"] for r in done} >= {"FastExact"} and len(done) >= 2
    for r in done:
        # the second completion is inferred again, not answered from the answers kept: several
        # inferences, more than the millisecond the seconds are rounded to
        assert float(r["seconds"]) > 0 and "dummy-key" in r["completion"]
    # the exact methods agree on the completion
    assert len({r["completion"] for r in done}) <= 1


def test_sim_report_recomputes_from_the_csvs(sim_run_copy, capsys):
    written = (sim_run_copy / "statistics.csv").read_text()
    (sim_run_copy / "statistics.csv").unlink()
    capsys.readouterr()
    assert main(["sim", "report", str(sim_run_copy)]) == 0
    printed = capsys.readouterr().out
    assert (sim_run_copy / "statistics.csv").read_text() == written
    assert "over 2 seed(s)" in printed and "Designator-only ceiling" in printed
    assert "Table 7.3" in printed and "Average location rank" in printed
    assert "Table 7.4" in printed and "EnumerationAsk" in printed


def test_a_measurement_that_takes_too_long_is_reported_not_awaited(cli_run):
    row = measure(cli_run / "memory", "EnumerationAsk", "(an object (type mug))", timeout=0.01)
    assert row["status"] == "timeout >0.01 s" and row["seconds"] == ""


def test_statistics_from_hand_made_rows():
    def row(i, **values):
        return {"kitchen": "test-00", "object": str(i), **{k: str(v) for k, v in values.items()}}

    informed = [row(i, success=s) for i, s in reversed(list(enumerate((1, 1, 0, 0))))]
    theory = [
        row(i, estimated_success=e, type_rank=r, mln_success=ms, mln_tries=mt, naive_success=1, naive_tries=nt)
        for i, (e, r, ms, mt, nt) in enumerate(
            [(0.9, 1, 1, 1, 2), (0.5, 3, 1, 2, 4), (0.2, "", 0, 3, 6), (0.6, 2, 0, 1, 7)]
        )
    ]
    mln = [row(i, success=s, tries=t) for i, (s, t) in enumerate([(1, 1), (0, 2), (0, 4), (0, 3)])]
    naive = [row(i, success=s, tries=t) for i, (s, t) in enumerate([(1, 7), (1, 1), (1, 1), (0, 7)])]
    stats = table_7_3(informed, naive, mln, theory)
    ours = [s.ours for s in stats]
    assert ours == pytest.approx([50, 55, 75, 75, 2.0, 25, 1, 3, 75, 3, 7, 50, 1.5, 2, 100, 4.75, None])
    assert [s.objects for s in stats][:8] == [4, 4, 4, 4, 3, 4, 1, 3]
    assert [s.thesis for s in stats][5:8] == [54, 1.41, 1.83]
    summaries = summarise([stats])
    assert [s.mean for s in summaries] == pytest.approx(ours) and all(s.low is None for s in summaries)
    assert "None" in format_statistics(summaries, 1).splitlines()[-1]


def test_seeds_are_summarised_by_mean_and_t_interval():
    runs = [
        [Statistic("s", "share (%)", v, 62, 50), Statistic("s", "tries", t, None, n)]
        for v, t, n in [(40.0, 1.0, 3), (60.0, 2.0, 4), (80.0, 3.0, 5), (99.0, None, 0)]
    ]
    share, tries = summarise(runs)
    assert share.mean == pytest.approx(69.75) and (share.seeds, share.objects) == (4, 200)
    low, high = interval([40.0, 60.0, 80.0, 99.0])
    assert (share.low, share.high) == (pytest.approx(low), 100.0)  # a share's interval is clipped to 100 %
    assert tries.mean == 2.0 and tries.seeds == 3 and tries.objects == 12  # seeds without a value left out
    # mean 2 +- t(0.975, 2) * sem, the lower end clipped at 0 (no statistic here is negative)
    assert tries.low == 0.0 and tries.high == pytest.approx(2.0 + 4.302653 / 3**0.5)


def test_location_comparison_ignores_property_order():
    a = Designator("location", (("ON", "CounterTop"), ("NAME", "kitchen_island_counter_top")))
    b = Designator("location", (("NAME", "kitchen_island_counter_top"), ("ON", "CounterTop")))
    other = Designator("location", (("ON", "CounterTop"),))
    assert same_location(a, b) and not same_location(a, other) and not same_location(a, None)
    candidates = [
        Designator("object", (("TYPE", "MUG"),)),
        Designator("object", (("TYPE", "MUG"), ("AT", other))),
        Designator("object", (("TYPE", "MUG"), ("AT", b))),
    ]
    assert tries_until(candidates, a) == (True, 3)
    assert tries_until(candidates[:2], a) == (False, 2)


class FakeMemory:
    """Answers the theoretical test's three questions; records what it was asked."""

    def __init__(self, location: Designator):
        self.location, self.asked = location, []

    def success_probability(self, task, goal_pattern, parameters):
        self.asked.append((task, goal_pattern, sorted(parameters)))
        return SuccessEstimate(0.7, Distribution((("OBJECT-NOT-FOUND", 0.3),)), True)

    def expected_objects(self, location, task, goal_pattern):
        self.asked.append((task, goal_pattern, location))
        return Distribution((("MUG", 0.5), ("POT", 0.3), ("BOWL", 0.2)))

    def complete(self, designator, task, goal_pattern, parameter):
        self.asked.append((task, goal_pattern, parameter))
        yield Completion(designator)
        yield Completion(designator.with_property("AT", self.location))


def test_theoretical_test_asks_the_memory_and_compares_with_the_training_object():
    obj = SampledObject(0, "pot", "drawer_fridge_upper", (1.5, -1.0, 0.6), ("DUMMY-KEY-1", "dummy-val-2"))
    memory = FakeMemory(location_designator("drawer_fridge_upper"))
    row = theoretical(memory)(None, obj, THESIS_TABLES)
    assert row["estimated_success"] == 0.7 and row["type_rank"] == 2 and row["types_expected"] == 3
    assert (row["mln_success"], row["mln_tries"]) == (1, 2)
    assert (row["naive_success"], row["naive_tries"]) == (1, LOCATIONS.index("drawer_fridge_upper") + 1)
    assert memory.asked == [
        ("ACHIEVE", "LOC ?OBJ ?LOC", ["?OBJ"]),  # the object designator only (listing 4.30)
        ("PERCEIVE-OBJECT", "A ?OBJ-DESIG", location_designator("drawer_fridge_upper")),
        ("ACHIEVE", "LOC ?OBJ ?LOC", "?OBJ"),
    ]


def test_sim_report_without_a_run_says_so(tmp_path, capsys):
    assert main(["sim", "report", str(tmp_path)]) == 1
    assert "informed.csv is missing" in capsys.readouterr().err


def test_sim_report_reads_a_run_of_the_single_seed_layout(cli_run, tmp_path, capsys):
    import shutil

    old = tmp_path / "old"
    shutil.copytree(cli_run, old)
    assert main(["sim", "report", str(old)]) == 0
    assert "over 1 seed(s)" in capsys.readouterr().out and (old / "statistics.csv").exists()


@pytest.mark.parametrize("value", ["0", "-2", "two"])
def test_sim_run_rejects_a_bad_number_of_seeds(tmp_path, value, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["sim", "run", "--out", str(tmp_path), "--seeds", value])
    assert stop.value.code == 2 and "--seeds" in capsys.readouterr().err


def test_an_interval_that_misses_its_mean_draws_no_negative_error_bar(tmp_path):
    """A paired bootstrap's percentile interval may lie a hair beside the sample's
    own mean; the chart draws that end at the mean (matplotlib refuses negative bars)."""
    from sim_eval.report import _error_bar, chart
    from sim_eval.statistics import Summary

    beside = Summary(
        "Success prediction", "Brier score: memory - frequency per location", 0.01, 0.0100003, 0.02, 5, 1000, None
    )
    assert _error_bar(beside) == (0.0, pytest.approx(0.01))
    chart([beside], tmp_path / "chart.png")
    assert (tmp_path / "chart.png").stat().st_size > 0
