"""``make demo``: the three use cases of thesis figure 1.1 on a memory it learns.

1. FastExact against EnumerationAsk on the MLN of thesis listing 2.5 (bundled
   with :mod:`pracmln_fastexact`), P(Likes(Marc,Pizza) | CSS(Marc)) = 0.89998.
2. A few plan executions are written as CRAM logs (OWL task tree plus
   designator documents, through :mod:`memory_builder.log_writer`) and learned
   into a memory (``out/demo/memory``, :mod:`queries.demo_memory`); as on a
   real robot, every object designator carries the pose perception gave it.
3. The memory is asked what a plan asks: which objects to expect at a
   location, how likely a parametrised plan is to succeed, and how to
   complete an under-specified designator, best candidate first.
"""

from __future__ import annotations

import argparse
from pathlib import Path

OUT = Path("out/demo")
EXACT_METHODS = ("EnumerationAsk", "FastExact")


def pizza_query(method: str) -> dict[str, float]:
    """Query ``Likes`` on the pizza MLN and evidence of thesis listing 2.5 with ``method``; return P by atom."""
    import pracmln_fastexact

    from pracmln import MLN, Database, MLNQuery

    mln = MLN.load(pracmln_fastexact.example_path("pizza.mln"), grammar="StandardGrammar")
    db = Database.load(mln, pracmln_fastexact.example_path("pizza.db"))[0]
    result = MLNQuery(mln=mln, db=db, method=method, queries="Likes", multicore=False, verbose=False).run()
    return {atom: float(p) for atom, p in sorted(result.results.items())}


def run(args: argparse.Namespace | None = None) -> int:
    """Run the demo (module docstring), printing what each step finds; return the exit status."""
    from queries import RobotMemory, parse_designator, to_cram
    from queries.demo_memory import EXPERIENCE, learn_demo_memory

    print(
        "1. P(Likes(x,Pizza) | ComputerScienceStudent(Marc)), thesis listing 2.5 (by hand: Likes(Marc,Pizza) = 0.89998)"
    )
    for method in EXACT_METHODS:
        for atom, p in pizza_query(method).items():
            print(f"   {method:<15} {atom:<22} {p:.5f}")

    print(f"\n2. Learning {len(EXPERIENCE)} plan executions written as a CRAM log")
    memory = RobotMemory(learn_demo_memory(OUT, verbose=True))

    print('\n3. What is expected on the Cupboard "kitchen_sink_block"? (listing 4.29)')
    location = parse_designator('(a location (on "Cupboard") (name "kitchen_sink_block"))')
    for value, p in memory.expected_objects(location, "PERCEIVE-OBJECT", "A ?OBJ-DESIG").ranking:
        print(f"   {p:.3f}  {value}")

    print("\n4. Will picking up these mugs succeed? (listing 4.30)")
    for text in (
        '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))',
        '(an object (type mug) (at (a location (on "Dishwasher"))))',
        '(an object (type mug))',
    ):  # partly known: the memory sums over the rest
        estimate = memory.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ", {"?OBJ": parse_designator(text)})
        print(f"   P(success) = {estimate.success:.3f}  for {text}")

    print("\n5. Where to pick up a mug? Completions of (an object (type mug)), best first (section 6.3)")
    candidates = memory.complete(parse_designator("(an object (type mug))"), "ACHIEVE", "OBJECT-IN-HAND ?OBJ")
    for i, candidate in zip(range(3), candidates):
        print(f"   try {i + 1}: {to_cram(candidate.designator)}  (P = {candidate.probability:.3f})")
    return 0


def register(subparsers) -> None:
    """Add the ``demo`` command to ``subparsers``."""
    parser = subparsers.add_parser("demo", help="run the end-to-end demo")
    parser.set_defaults(handler=run)


if __name__ == "__main__":
    raise SystemExit(run())
