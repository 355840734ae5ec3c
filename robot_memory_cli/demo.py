"""``make demo``: the smallest honest end-to-end run available.

It loads the MLN of thesis listing 2.5 (bundled with
:mod:`pracmln_fastexact`), asks P(Likes(Marc,Pizza) | ComputerScienceStudent(Marc))
with every exact inference method registered in pracmln and prints the
probabilities beside the value computed by hand in thesis section 2.4.4
(about 0.89998).
"""
from __future__ import annotations

import argparse
from importlib import resources

import pracmln_fastexact  # noqa: F401  (compat layer, FastExact registration)
from pracmln import MLN, Database, MLNQuery

EXACT_METHODS = ("EnumerationAsk", "FastExact")


def example_path(name: str) -> str:
    return str(resources.files("pracmln_fastexact") / "examples" / name)


def pizza_query(method: str) -> dict[str, float]:
    mln = MLN.load(example_path("pizza.mln"), grammar="StandardGrammar")
    db = Database.load(mln, example_path("pizza.db"))[0]
    result = MLNQuery(mln=mln, db=db, method=method, queries="Likes",
                      multicore=False, verbose=False).run()
    return {atom: float(p) for atom, p in sorted(result.results.items())}


def run(args: argparse.Namespace | None = None) -> int:
    from pracmln.mln.methods import InferenceMethods

    print("P(Likes(x, Pizza) | ComputerScienceStudent(Marc)) on thesis listing 2.5")
    print("(by hand, thesis section 2.4.4: Likes(Marc,Pizza) = 0.89998)")
    for method in EXACT_METHODS:
        if method not in InferenceMethods.id2clazz:
            continue
        for atom, p in pizza_query(method).items():
            print(f"  {method:<15} {atom:<22} {p:.5f}")
    return 0


def register(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="run the end-to-end demo")
    parser.set_defaults(handler=run)


if __name__ == "__main__":
    raise SystemExit(run())
