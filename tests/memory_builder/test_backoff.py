"""Back-off weights: the fit is an independent regression, shrinkage comes from
the data, an irrelevant property costs nothing, incremental = batch."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sklearn.linear_model import LogisticRegression

from memory_builder import backoff, logistic
from memory_builder.binning import Bins
from memory_builder.errors import MemoryFormatError
from memory_builder.memory import BACKOFF, EpisodeRecord, Memory, merge
from memory_builder.mln_design import NO_PROPERTY, TasklessFormula
from memory_builder.training import Example, counts_of_examples

GOAL = ("ACHIEVE", "OBJECT-IN-HAND ?OBJ")


def pair(a, b) -> TasklessFormula:
    return TasklessFormula(*sorted((a, b)))


def task(*props, failure=" ") -> Example:
    """One task whose ?OBJ designator has ``props`` (as the memory keeps tasks: its pairs)."""
    props = list(props) if len(props) > 1 else [*props, NO_PROPERTY]
    features = tuple(sorted(("?OBJ", pair(a, b)) for i, a in enumerate(props) for b in props[i + 1 :]))
    return Example(*GOAL, failure, features)


TYPES = [("object.TYPE", t) for t in ("MUG", "CUP", "PLATE")]
PLACES = [("object.AT", p) for p in ("table", "sink")]
#: a hand-made training set with three outcomes: (type, place, outcome, count)
HAND_MADE = [
    (0, 0, " ", 5),
    (0, 0, "DROPPED", 1),
    (0, 1, " ", 2),
    (0, 1, "UNREACHABLE", 3),
    (1, 0, " ", 4),
    (1, 0, "DROPPED", 2),
    (1, 1, "UNREACHABLE", 2),
    (1, 1, " ", 1),
    (2, 0, " ", 3),
    (2, 1, "DROPPED", 1),
    (2, 1, "UNREACHABLE", 2),
    (2, 0, "DROPPED", 1),
]


def hand_made() -> Counter:
    return Counter({task(TYPES[t], PLACES[p], failure=f): n for t, p, f, n in HAND_MADE})


def _problem(examples: Counter):
    """The goal's regression as the module builds it: rows, columns, groups."""
    rows = [(backoff.columns_of(e, Bins()), e.failure, n) for e, n in sorted(examples.items())]
    columns = backoff._kept_columns(rows)
    return rows, columns


def test_the_map_fit_is_scikit_learns_regression_with_a_prior_per_column():
    """For fixed precisions, the MAP slopes equal scikit-learn's multinomial
    regression on columns scaled by 1/sqrt(alpha) (so that its one C = 1 is
    alpha per column), counts as sample weights."""
    examples = hand_made()
    rows, columns = _problem(examples)
    classes = sorted({F for _, F, _ in rows})
    alpha = np.array([0.5 if backoff.group_of(j)[0] == "single" else 4.0 for j in columns])
    entries = {
        (r, columns.index(j)): x for r, (found, _, _) in enumerate(rows) for j, x in found.items() if j in columns
    }
    problem = logistic.Problem(entries, [n for *_, n in rows], [classes.index(F) for _, F, _ in rows], 3, len(columns))
    theta = logistic.fit(problem, alpha)
    x = np.zeros((len(rows), len(columns)))
    for (r, j), value in entries.items():
        x[r, j] = value
    reference = LogisticRegression(C=1.0, tol=1e-12, max_iter=100_000).fit(
        x / np.sqrt(alpha), [F for _, F, _ in rows], sample_weight=[n for *_, n in rows]
    )
    assert list(reference.classes_) == classes
    assert np.abs(theta[:, :-1] - reference.coef_ / np.sqrt(alpha)).max() < 1e-6
    centred = theta[:, -1] - theta[:, -1].mean()
    assert np.abs(centred - (reference.intercept_ - reference.intercept_.mean())).max() < 1e-6


def _block_traces(x, counts, theta, alpha):
    """alpha_j tr((H_j + alpha_j I)^-1) computed densely, feature by feature."""
    logits = x @ theta[:, :-1].T + theta[:, -1]
    p = np.exp(logits - logits.max(axis=1, keepdims=True))
    p /= p.sum(axis=1, keepdims=True)
    out = []
    for j in range(x.shape[1]):
        block = sum(n * x[i, j] ** 2 * (np.diag(p[i]) - np.outer(p[i], p[i])) for i, n in enumerate(counts))
        out.append(alpha[j] * np.trace(np.linalg.inv(block + alpha[j] * np.eye(len(p[0])))))
    return np.array(out)


def test_the_prior_variances_are_the_evidence_fixed_point():
    """MacKay's fixed point, checked with a dense computation of its own: every
    group's precision is gamma / |theta|^2 (or at a bound)."""
    examples = hand_made()
    fit = backoff.fit_goal(examples)
    rows, columns = _problem(examples)
    x = np.zeros((len(rows), len(columns)))
    for r, (found, _, _) in enumerate(rows):
        for j, value in found.items():
            if j in columns:
                x[r, columns.index(j)] = value
    theta = np.array([[fit.slopes[(F, j)] for j in columns] + [fit.intercepts[F]] for F in fit.classes])
    groups = [backoff.group_of(j) for j in columns]
    alpha = np.array([1.0 / fit.variances[g] for g in groups])
    traces = _block_traces(x, [n for *_, n in rows], theta, alpha)
    for g in set(groups):
        members = [i for i, h in enumerate(groups) if h == g]
        gamma = sum(len(fit.classes) - traces[i] for i in members)
        norm = float((theta[:, members] ** 2).sum())
        a = 1.0 / fit.variances[g]
        if backoff.ALPHA_MIN < a < backoff.ALPHA_MAX:
            assert gamma / norm == pytest.approx(a, rel=1e-4)


def test_features_in_the_same_tasks_as_a_lower_level_are_left_out():
    examples = hand_made()
    _, columns = _problem(examples)
    singles = {what for _, what in columns if not isinstance(what, TasklessFormula)}
    assert singles == set(TYPES) | set(PLACES)
    # a property in every task is the intercept's column; a pair in every task of one of its properties is that one
    constant = Counter({task(TYPES[t], PLACES[0], ("object.COLOR", "RED"), failure=f): n for t, _, f, n in HAND_MADE})
    _, columns = _problem(constant)
    assert ("?OBJ", ("object.COLOR", "RED")) not in columns
    assert not any(isinstance(what, TasklessFormula) and ("object.COLOR", "RED") in what for _, what in columns)


def _relevant_and_irrelevant(seed: int, n: int, levels: int, noise_levels: int, with_noise: bool) -> Counter:
    rng = np.random.default_rng(seed)
    logits = rng.uniform(-2, 2, levels)
    a, b = rng.integers(0, levels, n), rng.integers(0, noise_levels, n)
    succeeded = rng.uniform(size=n) < 1 / (1 + np.exp(-logits[a]))
    out: Counter = Counter()
    for i in range(n):
        props = [("object.A", f"a{a[i]}")] + ([("object.B", f"b{b[i]}")] if with_noise else [])
        out[task(*props, failure=" " if succeeded[i] else "FAILED")] += 1
    return out


@settings(max_examples=12, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), levels=st.integers(2, 4), noise_levels=st.integers(2, 6))
def test_a_property_independent_of_the_outcome_moves_no_estimate(seed, levels, noise_levels):
    """3,000 tasks whose outcome depends on A only, also carrying B drawn at
    random: every estimate with B is within 0.05 of the estimate learned
    without B (measured: at most 0.04 over 30 seeds)."""
    with_b = backoff.fit_goal(_relevant_and_irrelevant(seed, 3000, levels, noise_levels, True))
    without_b = backoff.fit_goal(_relevant_and_irrelevant(seed, 3000, levels, noise_levels, False))
    for i in range(levels):
        alone = without_b.probability(" ", task(("object.A", f"a{i}")).features)
        for j in range(noise_levels):
            both = with_b.probability(" ", task(("object.A", f"a{i}"), ("object.B", f"b{j}")).features)
            assert abs(both - alone) <= 0.05


def test_a_sparse_pair_falls_back_to_its_parts():
    """Type and place act additively in 400 tasks; one (type, place) cell was
    seen twice, both failed.  Its estimate stays near the additive one, not 0."""
    rng = np.random.default_rng(3)
    examples: Counter = Counter()
    effect = {"MUG": 1.0, "CUP": -0.5, "PLATE": 0.0}
    place = {"table": 0.5, "sink": -0.5, "shelf": 0.0}
    for _ in range(400):
        t, p = rng.choice(list(effect)), rng.choice(["table", "sink"])
        ok = rng.uniform() < 1 / (1 + np.exp(-(effect[t] + place[p])))
        examples[task(("object.TYPE", t), ("object.AT", p), failure=" " if ok else "FAILED")] += 1
    examples[task(("object.TYPE", "MUG"), ("object.AT", "shelf"), failure="FAILED")] += 2
    fit = backoff.fit_goal(examples)
    sparse = fit.probability(" ", task(("object.TYPE", "MUG"), ("object.AT", "shelf")).features)
    assert 0.4 < sparse < 0.85  # the additive model says about 0.73; the two failures pull it down a little


def _record(i: int) -> EpisodeRecord:
    return EpisodeRecord(f"{i:064x}", f"episode-{i}", 1, 1, 1, 0)


DISTANCES = ["0.105", "0.221", "0.348", "0.452", "0.511", "0.689", "0.74", "0.913", "1.25", "1.5"]
episodes = st.lists(
    st.lists(
        st.tuples(
            st.sampled_from([GOAL, ("ACHIEVE", "LOC ?OBJ ?LOC")]),
            st.sampled_from(TYPES),
            st.sampled_from(PLACES),
            st.sampled_from(DISTANCES),
            st.sampled_from([" ", " ", "DROPPED", "UNREACHABLE"]),
        ),
        min_size=1,
        max_size=8,
    ),
    min_size=2,
    max_size=5,
)


def _batch(tasks) -> Counter:
    return Counter(
        Example(goal[0], goal[1], f, task(t, p, ("object.DISTANCE", d), failure=f).features)
        for goal, t, p, d, f in tasks
    )


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(episodes=episodes)
def test_learning_episodes_one_at_a_time_gives_the_memory_learned_at_once(tmp_path_factory, episodes):
    """Byte for byte: every goal is refitted from a cold start on all its tasks,
    and the bins are a function of all tasks; the episodes' order does not matter."""
    batches = [_batch(tasks) for tasks in episodes]
    root = tmp_path_factory.mktemp("incremental")
    at_once, one_by_one, reversed_order = Memory(root / "a"), Memory(root / "b"), Memory(root / "c")
    at_once.add_episodes(
        [_record(i) for i in range(len(batches))],
        sum(map(counts_of_examples, batches), start=counts_of_examples(Counter())),
    )
    at_once.save()
    for i, batch in enumerate(batches):
        one_by_one.add_episode(_record(i), counts_of_examples(batch))
        one_by_one.save()
    for i, batch in reversed(list(enumerate(batches))):
        reversed_order.add_episode(_record(i), counts_of_examples(batch))
        reversed_order.save()
    for memory in (one_by_one, reversed_order):
        assert Memory.open(memory.directory).weight_mode == BACKOFF
        for name in ("memory.json", "memory.mln", "memory-taskless.mln", "training.db"):
            assert (memory.generation / name).read_bytes() == (at_once.generation / name).read_bytes(), name


def test_a_damaged_backoff_row_is_a_damaged_memory(tmp_path):
    memory = Memory(tmp_path / "m")
    memory.add_episode(_record(0), counts_of_examples(hand_made()))
    memory.save()
    data = json.loads(memory.memory_path.read_text())
    assert data["weights"] == BACKOFF and data["backoff_singles"]
    data["backoff_singles"][0][5] = "NEVER-SEEN"
    memory.memory_path.write_text(json.dumps(data))
    with pytest.raises(MemoryFormatError, match=r"backoff_singles\[0\].*never learned"):
        Memory.open(tmp_path / "m")
    data["backoff_singles"] = []
    data["bins"] = [["object.DISTANCE", [1.0, 0.5]]]
    memory.memory_path.write_text(json.dumps(data))
    with pytest.raises(MemoryFormatError, match=r"\$\.bins.*not increasing"):
        Memory.open(tmp_path / "m")


def test_merging_two_memories_gives_the_memory_learned_at_once(tmp_path):
    first = Counter(
        {
            task(TYPES[t], PLACES[p], ("object.DISTANCE", d), failure=f): n
            for (t, p, f, n), d in zip(HAND_MADE, DISTANCES)
        }
    )
    second = Counter(
        {
            task(TYPES[p % 3], PLACES[t % 2], ("object.DISTANCE", d), failure=f): n
            for (t, p, f, n), d in zip(HAND_MADE, reversed(DISTANCES))
        }
    )
    a, b, both = Memory(tmp_path / "a"), Memory(tmp_path / "b"), Memory(tmp_path / "both")
    a.add_episode(_record(0), counts_of_examples(first))
    b.add_episode(_record(1), counts_of_examples(second))
    both.add_episodes([_record(0), _record(1)], counts_of_examples(first + second))
    for memory in (a, b, both):
        memory.save()
    merged = merge(tmp_path / "a", tmp_path / "b", tmp_path / "merged")
    assert merged.weight_mode == BACKOFF and merged.bins == both.bins
    for name in ("memory.mln", "memory-taskless.mln", "training.db"):
        assert (merged.generation / name).read_bytes() == (both.generation / name).read_bytes(), name
