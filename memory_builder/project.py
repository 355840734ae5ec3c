"""The memory's pracmln project ``memory.pracmln`` (docs/pracmln-on-python311.md §6).

A ZIP with ``mlns/`` (task and task-less MLN), ``dbs/`` (the training
databases and ``success-query.db``), ``learn.conf`` and ``query.conf``.  The
query preset opens the memory ready for a success query (thesis listing
4.30): ``success-query.db`` holds the evidence of one learned task and
designator, the query is ``failure`` and the method FastExact, so that a user
of ``robot-memory gui`` presses Start and sees P(failure | task, designator).
Conf values are strings and 0/1 only: pracmln reads them back with ``eval``.
"""

from __future__ import annotations

import io
import json
import zipfile

from .escaping import quote
from .mln_design import DESIGNATOR, NO_FAILURE, NO_PARAMETER, TASK, property_atoms

SUCCESS_DB = "success-query.db"
#: The query preset of a memory's project.
QUERY_PRESET = {
    "method": "FastExact",
    "queries": "failure",
    "db": SUCCESS_DB,
    "grammar": "PRACGrammar",
    "logic": "FirstOrderLogic",
}
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def success_evidence(memory) -> str:
    """Return the evidence of a success query (thesis listing 4.30) for ``memory``.

    The task (name, goal pattern, goal parameter) is that of the memory's most
    frequent formula, preferring tasks that have failed at least once and then
    tasks that have a goal parameter; its designator gets the two properties
    of that formula plus, greedily by count,
    every property that occurs in a formula of the same task together with one
    already chosen and has a key not yet used -- for the kitchen examples the
    ``MUG`` on the ``Cupboard`` at the ``kitchen_sink_block`` of the listing.
    ``failure`` is left out, so that it can be queried.
    """
    counts = memory.task_counts
    if not counts:
        raise ValueError(f"{memory.directory}: the memory has learned nothing yet")
    failed = {(f.name, f.goal_pattern, f.parameter) for f in counts if f.failure != NO_FAILURE}
    ranked = sorted(
        counts.items(),
        key=lambda kv: (
            (kv[0].name, kv[0].goal_pattern, kv[0].parameter) not in failed,
            kv[0].parameter == NO_PARAMETER,
            -kv[1],
            kv[0],
        ),
    )
    top = ranked[0][0]
    context = (top.name, top.goal_pattern, top.parameter)
    chosen = list(top.properties)
    added = True
    while added:
        added = False
        for formula, _ in ranked:
            if (formula.name, formula.goal_pattern, formula.parameter) != context:
                continue
            pair = list(formula.properties)
            for known, other in ((pair[0], pair[1]), (pair[1], pair[0])):
                if known in chosen and other[0] not in {k for k, _ in chosen}:
                    chosen.append(other)
                    added = True
                    break
            if added:
                break
    atoms = [
        f"name({TASK},{quote(top.name)})",
        f"goalPattern({TASK},{quote(top.goal_pattern)})",
        f"goalParameter({DESIGNATOR},{TASK})",
        f"goalParameterKey({DESIGNATOR},{quote(top.parameter)})",
    ]
    atoms += property_atoms(chosen, [f"Property{i}" for i in range(len(chosen))], DESIGNATOR)
    header = [
        "// Evidence for a success query (thesis listing 4.30): query failure,",
        f"// i.e. P(failure({TASK},?f) | this task and its goal parameter designator).",
    ]
    return "\n".join(header + atoms) + "\n"


def project_bytes(memory, texts: dict[str, str], mln_file: str, db_file: str) -> bytes:
    """Return the ``.pracmln`` archive of ``memory`` holding the files in ``texts``."""
    common = {
        "grammar": "PRACGrammar",
        "logic": "FirstOrderLogic",
        "multicore": 0,
        "verbose": 0,
        "profile": 0,
        "ignore_unknown_preds": 0,
        "save": 0,
    }
    query = dict(
        common,
        mln=mln_file,
        db=db_file,
        emln="",
        use_emln=0,
        params="",
        cw=0,
        cw_preds="",
        output_filename="success-query.result",
    )
    dbs = {}
    if memory.task_counts:
        query.update(QUERY_PRESET)
        dbs[SUCCESS_DB] = success_evidence(memory)
    else:
        query.update(method="EnumerationAsk", queries="failure")
    learn = dict(
        common,
        mln=mln_file,
        db=db_file,
        method="LL",
        params="",
        pattern="",
        qpreds="",
        epreds="",
        discr_preds=0,
        use_prior=0,
        prior_mean=0,
        prior_stdev=5,
        use_initial_weights=0,
        incremental=0,
        shuffle=0,
        ignore_zero_weight_formulas=0,
        output_filename="learnt.mln",
    )
    entries = {"learn.conf": json.dumps(learn, indent=4), "query.conf": json.dumps(query, indent=4)}
    for name, text in texts.items():
        entries[f"mlns/{name}" if name.endswith(".mln") else f"dbs/{name}"] = text
    entries.update({f"dbs/{name}": text for name, text in dbs.items()})
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, text in entries.items():
            info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, text)
    return buffer.getvalue()
