"""``make demo``: the three use cases of thesis figure 1.1 on a memory it learns.

1. FastExact against EnumerationAsk on the MLN of thesis listing 2.5 (bundled
   with :mod:`pracmln_fastexact`), P(Likes(Marc,Pizza) | CSS(Marc)) = 0.89998.
2. A few plan executions are written as CRAM logs (OWL task tree plus
   designator documents, through :mod:`memory_builder.log_writer`) and learned
   into a memory (``out/demo/memory``); as on a real robot, every object
   designator carries the pose perception gave it (a hard-coded pose).
3. The memory is asked what a plan asks: which objects to expect at a
   location, how likely a parametrised plan is to succeed, and how to
   complete an under-specified designator, best candidate first.
"""
from __future__ import annotations

import argparse
import shutil
from importlib import resources
from pathlib import Path

import pracmln_fastexact  # noqa: F401  (compat layer, FastExact registration)
from pracmln import MLN, Database, MLNQuery

EXACT_METHODS = ("EnumerationAsk", "FastExact")
OUT = Path("out/demo")

PICK = [["OBJECT-IN-HAND", "?OBJ"]]
PERCEIVE = [["A", "?OBJ-DESIG"]]
NOT_FOUND = "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"
UNREACHABLE = "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE"

#: (goal, object designator, failure): what the robot did in the demo kitchen.
EXPERIENCE = [
    (PICK, '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PICK, '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PICK, '(an object (type mug) (at (a location (on "Cupboard") (name "pancake_table"))))', None),
    (PICK, '(an object (type mug) (at (a location (on "Dishwasher") (name "drawer_sinkblock_dishwasher"))))',
     UNREACHABLE),
    (PICK, '(an object (type plate) (at (a location (on "Cupboard") (name "pancake_table"))))', None),
    (PICK, '(an object (type fork) (at (a location (on "Drawer") (name "drawer_island_left_upper"))))', None),
    (PERCEIVE, '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PERCEIVE, '(an object (type bowl) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PERCEIVE, '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PERCEIVE, '(an object (type fork) (at (a location (on "Drawer") (name "drawer_island_left_upper"))))',
     NOT_FOUND),
]


def example_path(name: str) -> str:
    return str(resources.files("pracmln_fastexact") / "examples" / name)


def pizza_query(method: str) -> dict[str, float]:
    mln = MLN.load(example_path("pizza.mln"), grammar="StandardGrammar")
    db = Database.load(mln, example_path("pizza.db"))[0]
    result = MLNQuery(mln=mln, db=db, method=method, queries="Likes",
                      multicore=False, verbose=False).run()
    return {atom: float(p) for atom, p in sorted(result.results.items())}


def learn_demo_memory(out: Path = OUT) -> Path:
    """Write the demo's plan executions as a CRAM log and learn them."""
    from memory_builder import learn
    from memory_builder.log_writer import Goal, PoseStamped, write_goals
    from queries import parse_designator

    if out.exists():
        shutil.rmtree(out)
    goals = []
    for pattern, designator, failure in EXPERIENCE:
        context = "GOAL-ACHIEVE" if pattern is PICK else "GOAL-PERCEIVE-OBJECT"
        key = "?OBJ" if pattern is PICK else "?OBJ-DESIG"
        pose = {key: {"POSE": PoseStamped("map", (1.2, 0.4 + 0.1 * len(goals), 0.9))}}
        goals.append(Goal(pattern, {key: parse_designator(designator)}, failure, context, pose))
    write_goals(out / "episode-1", goals)
    summary = learn([out / "episode-1"], out / "memory")
    print(f"  {summary.line()}")
    return out / "memory"


def run(args: argparse.Namespace | None = None) -> int:
    from queries import RobotMemory, parse_designator, to_cram

    print("1. P(Likes(x,Pizza) | ComputerScienceStudent(Marc)), thesis listing 2.5 "
          "(by hand: Likes(Marc,Pizza) = 0.89998)")
    for method in EXACT_METHODS:
        for atom, p in pizza_query(method).items():
            print(f"   {method:<15} {atom:<22} {p:.5f}")

    print(f"\n2. Learning {len(EXPERIENCE)} plan executions written as a CRAM log")
    memory = RobotMemory(learn_demo_memory())

    print('\n3. What is expected on the Cupboard "kitchen_sink_block"? (listing 4.29)')
    location = parse_designator('(a location (on "Cupboard") (name "kitchen_sink_block"))')
    for value, p in memory.expected_objects(location, "PERCEIVE-OBJECT", "A ?OBJ-DESIG").ranking:
        print(f"   {p:.3f}  {value}")

    print("\n4. Will picking up these mugs succeed? (listing 4.30)")
    for text in ('(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))',
                 '(an object (type mug) (at (a location (on "Dishwasher"))))',
                 '(an object (type mug))'):  # partly known: the memory sums over the rest
        estimate = memory.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ",
                                              {"?OBJ": parse_designator(text)})
        print(f"   P(success) = {estimate.success:.3f}  for {text}")

    print("\n5. Where to pick up a mug? Completions of (an object (type mug)), best first (section 6.3)")
    candidates = memory.complete(parse_designator("(an object (type mug))"),
                                 "ACHIEVE", "OBJECT-IN-HAND ?OBJ")
    for i, candidate in zip(range(3), candidates):
        print(f"   try {i + 1}: {to_cram(candidate.designator)}  (P = {candidate.probability:.3f})")
    return 0


def register(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="run the end-to-end demo")
    parser.set_defaults(handler=run)


if __name__ == "__main__":
    raise SystemExit(run())
