#!/usr/bin/env python3
"""FastExact vs pracmln's EnumerationAsk: time, speed-up and agreement.

Run on demand (never collected by pytest)::

    .venv/bin/python benchmarks/fastexact_vs_enumeration.py [--quick] [--cases REGEX]
                     [--enum-timeout S] [--fe-timeout S] [--seed N]

Cases
  (a) synthetic MLNs in the thesis's final design (section 4.6, predicates of
      listing 4.25, one conjunction per pair of properties of a training
      designator as in listing 4.26, weight c + ln(count), c = 40) learnt from
      random training designators over the objects and locations of tables
      7.1/7.2 (section 7.1.1), with 50, 150, 500, 1,500 and 5,000 formulas, and
      designator-completion queries in the style of listing 4.31 with one, two
      or three open property values;
  (b) every example shipped with pracmln (``pracmln.utils.locs.examples``),
      run with its project's query.conf (mln, db, queries, grammar, logic, cw,
      cw_preds); FastExact gets ``fallback=True``: non-conjunctive soft
      formulas are split into disjoint DNF conjunctions (the stats line says
      how many, and how many hard definitions ``a <=> phi`` were eliminated,
      as in meals), anything else it cannot count is enumerated.

Each method runs in its own subprocess (``--worker``) on the same .mln/.db
files, written to a temporary folder, single core, with a timeout per run and
an address-space limit (a run that exceeds either is reported, not fatal).
The time is that of ``MLNQuery(...).run()`` (materialising, grounding and
inference), without Python start-up and file parsing; each method is run
until one second has passed, at most five times (each run materialises a
fresh MLN, so no cache carries over), and the best run counts.  Both methods run with
``pracmln_fastexact`` imported -- the compatibility layer pracmln needs on
Python 3.11, including :mod:`pracmln_fastexact.speedups`, which makes
pracmln's materialisation and evidence handling faster for both;
``--pracmln-speedups off`` measures with pracmln's own versions of those
steps instead.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile
import time
import zipfile

from memory_builder.mln_design import PREDICATES as FINAL_DESIGN

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# --------------------------------------------------------------------------- targets

THESIS = {  # reference figures, 2 cores (EnumerationAsk, thesis FastExact), seconds
    'final-500-open3': '172-220 / 26-44',
    'final-150-open3': '11 / 2.5',
    'example-taxonomies': '0.7 / 35',
    'example-object-recognition': '1.5 / 18',
}
ABSOLUTE = {'final-500-open3': 0.5, 'final-5000-open3': 5.0}  # FastExact must finish within
SPEEDUP = 20.0  # where EnumerationAsk takes >= 1 s
REPEAT_FOR, REPEATS = 1.0, 5  # each method is run until 1 s has passed, at most 5 times; the best counts
EXAMPLE_SLOWDOWN = 1.5  # pracmln examples: FastExact <= 1.5 x EnumerationAsk

# --------------------------------------------------------------------------- final design (section 4.6)

PREDICATES = "\n".join(FINAL_DESIGN) + "\n"  # listing 4.25
TYPE, ON, NAME = 'object.TYPE', 'object.AT::location.ON', 'object.AT::location.NAME'

# table 7.1: object type -> location types
OBJECTS = {
    'PLATE': ['Oven', 'Drawer', 'Dishwasher'],
    'FORK': ['Drawer', 'Dishwasher'],
    'KNIFE': ['Drawer', 'Dishwasher'],
    'MUG': ['Drawer', 'Dishwasher'],
    'POT': ['Oven', 'Refrigerator'],
    'BOWL': ['Oven', 'Refrigerator'],
    'MONDAMIN': ['Refrigerator', 'CounterTop'],
    'SPATULA': ['Drawer', 'CounterTop'],
    'PANCAKE-MAKER': ['Drawer', 'CounterTop'],
    'ORANGE': ['CounterTop', 'Refrigerator'],
    'APPLE': ['CounterTop', 'Refrigerator'],
    'SUGAR-BOX': ['CounterTop'],
    'CEREAL': ['CounterTop'],
}
# table 7.2: location type -> location names
LOCATIONS = {
    'Dishwasher': ['drawer_sinkblock_dishwasher'],
    'Drawer': ['drawer_island_left_upper', 'drawer_island_right_upper'],
    'Oven': ['drawer_oven_upper'],
    'Refrigerator': ['drawer_fridge_upper'],
    'CounterTop': ['kitchen_island_counter_top', 'kitchen_sink_block_counter_top'],
}
PLANS = [
    'ACHIEVE',
    'PERCEIVE-OBJECT',
    'PERFORM',
    'ACHIEVE-LOC',
    'GRASP',
    'PUT-DOWN',
    'PICK-UP',
    'NAVIGATE',
    'SEARCH',
    'FETCH',
]
FAILURES = [
    ' ',
    'OBJECT-NOT-FOUND',
    'MANIPULATION-FAILURE',
    'NAVIGATION-FAILURE',
    'GRASP-FAILED',
    'LOCATION-NOT-REACHED',
    'LOST-OBJECT',
]
PATTERNS = [
    ('OBJECT-IN-HAND ?OBJ', '?OBJ'),
    ('A ?OBJ-DESIG', '?OBJ-DESIG'),
    ('OBJECT-PLACED-AT ?OBJ ?LOC', '?OBJ'),
    ('LOC ?OBJ ?LOC', '?OBJ'),
    ('OBJECT-PICKED ?OBJ', '?OBJ'),
    ('OBJECT-OPENED ?OBJ', '?OBJ'),
]
QUERY_CONTEXT = ('ACHIEVE', ' ', 'OBJECT-IN-HAND ?OBJ', '?OBJ')  # listing 4.31
C = 40.0


def q(s):
    return '"%s"' % s


def random_designator(rng):
    typ = rng.choice(sorted(OBJECTS))
    loc = rng.choice(OBJECTS[typ])
    return ((TYPE, typ), (ON, loc), (NAME, rng.choice(LOCATIONS[loc])))


def final_design_mln(nformulas, seed):
    """Learn a final-design MLN with exactly ``nformulas`` formulas from random
    training episodes: one formula per (task context, pair of properties of the
    goal-parameter designator), weight c + ln(count) (section 4.3)."""
    rng = random.Random(seed)
    ncontexts = max(1, nformulas // 45)
    contexts = [QUERY_CONTEXT]
    while len(contexts) < ncontexts:
        pattern, key = rng.choice(PATTERNS)
        ctx = (rng.choice(PLANS), rng.choice(FAILURES), pattern, key)
        if ctx not in contexts:
            contexts.append(ctx)
    counts = {}
    stale = 0
    while len(counts) < nformulas:
        # the query context is the most frequent one, as in the evaluation
        ctx = QUERY_CONTEXT if rng.random() < 0.3 else rng.choice(contexts)
        props = random_designator(rng)
        before = len(counts)
        for i in range(len(props)):
            for j in range(i + 1, len(props)):
                k = (ctx, props[i], props[j])
                if k in counts:
                    counts[k] += 1
                elif len(counts) < nformulas:
                    counts[k] = 1
        stale = stale + 1 if len(counts) == before else 0
        if stale > 500:  # the contexts are exhausted: add one
            pattern, key = rng.choice(PATTERNS)
            ctx2 = (rng.choice(PLANS), rng.choice(FAILURES), pattern, key)
            if ctx2 not in contexts:
                contexts.append(ctx2)
                stale = 0
    lines = [PREDICATES]
    for ((plan, failure, pattern, key), (k0, v0), (k1, v1)), n in counts.items():
        lines.append(
            '%.10f name(?t,%s) ^ failure(?t,%s) ^ goalPattern(?t,%s) ^ goalParameter(?d,?t) '
            '^ goalParameterKey(?d,%s) ^ designatorProperty(?dp0,?d) ^ propertyKey(?dp0,%s) '
            '^ propertyValue(?dp0,%s) ^ designatorProperty(?dp1,?d) ^ propertyKey(?dp1,%s) '
            '^ propertyValue(?dp1,%s)'
            % (C + math.log(n), q(plan), q(failure), q(pattern), q(key), q(k0), q(v0), q(k1), q(v1))
        )
    return '\n'.join(lines) + '\n'


def completion_db(open_values):
    """Listing 4.31 evidence; 1 open value: ON of OtherProperty; 2: also the NAME
    of a second property object; 3: also the TYPE value of MugProperty."""
    plan, failure, pattern, key = QUERY_CONTEXT
    ev = [
        'name(Task,%s)' % q(plan),
        'failure(Task,%s)' % q(failure),
        'goalPattern(Task,%s)' % q(pattern),
        'goalParameter(Designator,Task)',
        'goalParameterKey(Designator,%s)' % q(key),
        'designatorProperty(MugProperty,Designator)',
        'propertyKey(MugProperty,%s)' % q(TYPE),
        'designatorProperty(OtherProperty,Designator)',
        'propertyKey(OtherProperty,%s)' % q(ON),
    ]
    if open_values < 3:
        ev.append('propertyValue(MugProperty,%s)' % q('MUG'))
    if open_values >= 2:
        ev += ['designatorProperty(NameProperty,Designator)', 'propertyKey(NameProperty,%s)' % q(NAME)]
    return '\n'.join(ev) + '\n'


# --------------------------------------------------------------------------- cases


def synthetic_cases(sizes, tmp, seed):
    out = []
    for n in sizes:
        mlnfile = os.path.join(tmp, 'final-%d.mln' % n)
        with open(mlnfile, 'w') as f:
            f.write(final_design_mln(n, seed))
        for k in (1, 2, 3):
            dbfile = os.path.join(tmp, 'final-%d-open%d.db' % (n, k))
            with open(dbfile, 'w') as f:
                f.write(completion_db(k))
            out.append(
                dict(
                    name='final-%d-open%d' % (n, k),
                    kind='final',
                    mln=mlnfile,
                    db=dbfile,
                    grammar='PRACGrammar',
                    logic='FirstOrderLogic',
                    queries='propertyValue',
                    cw=False,
                    cw_preds=[],
                    formulas=n,
                )
            )
    return out


def example_cases(tmp, only=None):
    from pracmln.utils import locs

    out = []
    for name in sorted(os.listdir(locs.examples)):
        if only and name not in only:
            continue
        path = os.path.join(locs.examples, name, name + '.pracmln')
        if not os.path.exists(path):
            continue
        with zipfile.ZipFile(path) as z:
            conf = eval(z.read('query.conf').decode())  # pracmln reads it with eval, too
            members = z.namelist()
            if 'mlns/' + conf['mln'] not in members or 'dbs/' + conf['db'] not in members:
                # vegetarians' query.conf names a db the project does not hold: take its first db
                dbs = sorted(m[4:] for m in members if m.startswith('dbs/'))
                conf['db'] = conf['db'] if 'dbs/' + conf['db'] in members else dbs[0]
            for kind, member in (('mln', 'mlns/' + conf['mln']), ('db', 'dbs/' + conf['db'])):
                target = os.path.join(tmp, '%s-%s' % (name, os.path.basename(member)))
                with open(target, 'wb') as f:
                    f.write(z.read(member))
                conf[kind + 'file'] = target
        cw_preds = [p.strip() for p in str(conf.get('cw_preds', '')).split(',') if p.strip()]
        out.append(
            dict(
                name='example-' + name,
                kind='example',
                mln=conf['mlnfile'],
                db=conf['dbfile'],
                grammar=conf.get('grammar', 'PRACGrammar'),
                logic=conf.get('logic', 'FirstOrderLogic'),
                queries=conf.get('queries', ''),
                cw=bool(conf.get('cw', 0)),
                cw_preds=cw_preds,
                source='%s:%s + %s' % (name, conf['mln'], conf['db']),
            )
        )
    return out


# --------------------------------------------------------------------------- worker


def worker(method, casefile):
    import resource

    limit = int(os.environ.get('FE_BENCH_MEMORY_GB', '6')) << 30
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import warnings

    warnings.simplefilter('ignore')
    sys.path.insert(0, ROOT)
    import pracmln_fastexact  # noqa: F401  (compat layer, registers FastExact)
    from pracmln_fastexact import speedups

    import numpy as np

    if os.environ.get('FE_BENCH_SPEEDUPS') == 'off':
        speedups.uninstall()
    from pracmln import MLN, MLNQuery
    from pracmln.mln.database import parse_db

    with open(casefile) as f:
        case = json.load(f)
    out = {'method': method}
    try:
        with open(case['mln']) as f:
            mln = MLN(grammar=case['grammar'], logic=case['logic'])
            mln << f.read()
        with open(case['db']) as f:
            dbs = parse_db(mln, f.read())
        params = dict(
            mln=mln,
            db=dbs[0],
            method=method,
            queries=case['queries'],
            multicore=False,
            verbose=False,
            cw=case['cw'],
            cw_preds=case['cw_preds'],
        )
        if method == 'FastExact':
            params['fallback'] = True
        times = []
        with np.errstate(all='ignore'):
            while True:  # short runs: the best of a few, as timeit does
                t = time.perf_counter()
                inf = MLNQuery(**params).run()
                times.append(time.perf_counter() - t)
                if sum(times) >= REPEAT_FOR or len(times) >= REPEATS:
                    break
        out['time'], out['runs'] = min(times), len(times)
        with contextlib.suppress(Exception):  # Inference.run() alone, without pracmln's materialize/ground
            out['infer'] = float(inf._watch['inference'].elapsedtime)
        out['results'] = {k: float(v) for k, v in inf.results.items()}
        stats = getattr(inf, 'stats', None) or {}
        out['stats'] = {
            k: (v if isinstance(v, (int, float, str, bool)) or v is None else str(v)) for k, v in stats.items()
        }
    except MemoryError:
        out['error'] = 'MemoryError (> %d GB)' % (limit >> 30)
    except Exception as e:  # reported in the table
        out['error'] = '%s: %s' % (type(e).__name__, str(e).splitlines()[0][:120] if str(e) else '')
    print('@@RESULT@@' + json.dumps(out))


def run_worker(method, case, tmp, timeout):
    casefile = os.path.join(tmp, case['name'] + '.json')
    with open(casefile, 'w') as f:
        json.dump(case, f)
    env = dict(os.environ, PYTHONHASHSEED='0')
    try:
        proc = subprocess.run(
            [sys.executable, os.path.abspath(__file__), '--worker', method, casefile],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            cwd=tmp,
        )
    except subprocess.TimeoutExpired:
        return {'timeout': timeout}
    for line in proc.stdout.splitlines():
        if line.startswith('@@RESULT@@'):
            return json.loads(line[len('@@RESULT@@') :])
    tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ['exit %d' % proc.returncode]
    return {'error': 'worker died (exit %d): %s' % (proc.returncode, tail[0][:120])}


# --------------------------------------------------------------------------- table


def fmt_time(r):
    if 'timeout' in r:
        return 'timeout'
    if 'error' in r:
        return 'error'
    return '%.3f' % r['time']


def compare(fe, en):
    if 'results' not in fe or 'results' not in en:
        return '-'
    a, b = fe['results'], en['results']
    if set(a) != set(b):
        return 'keys differ'
    diffs = [abs(a[k] - b[k]) for k in a if math.isfinite(b[k])]
    if not diffs:
        return 'EA NaN'
    nan = sum(1 for k in b if not math.isfinite(b[k]))
    return '%.1e%s' % (max(diffs), ' (EA %d NaN)' % nan if nan else '')


def verdict(case, fe, en):
    """(target text, PASS/MISS/-)"""
    name = case['name']
    checks, texts = [], []
    ok_fe = 'time' in fe
    if name in ABSOLUTE:
        texts.append('FE <= %.1f s' % ABSOLUTE[name])
        checks.append(ok_fe and fe['time'] <= ABSOLUTE[name])
    en_time = en.get('time', en.get('timeout'))
    if case['kind'] == 'example':
        texts.append('FE <= %.1fx EA' % EXAMPLE_SLOWDOWN)
        if 'error' in en and ok_fe:
            checks.append(True)  # EA cannot do it at all
        elif en_time is None:
            checks.append(False)
        else:
            checks.append(ok_fe and fe['time'] <= EXAMPLE_SLOWDOWN * en_time)
    if en_time is not None and en_time >= 1.0:
        texts.append('>= %dx' % SPEEDUP)
        checks.append(ok_fe and en_time / max(fe['time'], 1e-9) >= SPEEDUP)
    if not checks:
        return '-', '-'
    return ', '.join(texts), 'PASS' if all(checks) else 'MISS'


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='small sizes only (50, 150 formulas; small examples)')
    ap.add_argument('--cases', default=None, help='regular expression on case names (e.g. "final-500|tweety")')
    ap.add_argument('--enum-timeout', type=float, default=None, help='seconds per EnumerationAsk run (300; quick 60)')
    ap.add_argument('--fe-timeout', type=float, default=None, help='seconds per FastExact run (300; quick 60)')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--json', default=None, help='also write all measurements to this file')
    ap.add_argument(
        '--pracmln-speedups',
        choices=('on', 'off'),
        default='on',
        help="pracmln_fastexact.speedups for both methods (default on)",
    )
    ap.add_argument('--worker', nargs=2, metavar=('METHOD', 'CASEFILE'), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return worker(*args.worker)
    sys.path.insert(0, ROOT)
    import pracmln_fastexact  # noqa: F401

    os.environ['FE_BENCH_SPEEDUPS'] = args.pracmln_speedups
    enum_timeout = args.enum_timeout or (60 if args.quick else 300)
    fe_timeout = args.fe_timeout or (60 if args.quick else 300)
    sizes = [50, 150] if args.quick else [50, 150, 500, 1500, 5000]
    quick_examples = {'alarm', 'hmm', 'smokers', 'taxonomies', 'tweety', 'object-recognition'}
    rows = []
    with tempfile.TemporaryDirectory(prefix='fastexact-bench-') as tmp:
        cases = synthetic_cases(sizes, tmp, args.seed) + example_cases(tmp, quick_examples if args.quick else None)
        if args.cases:
            cases = [c for c in cases if re.search(args.cases, c['name'])]
        header = (
            'case',
            'EnumAsk s',
            'FastExact s',
            'ratio',
            'run() EA/FE s',
            'route',
            'max|diff|',
            'thesis EA/FE s',
            'target',
            'verdict',
        )
        print(
            'FastExact vs EnumerationAsk -- %d cases, timeouts EA %gs / FE %gs, single core each, seed %d, '
            'pracmln speed-ups %s' % (len(cases), enum_timeout, fe_timeout, args.seed, args.pracmln_speedups),
            flush=True,
        )
        for case in cases:
            fe = run_worker('FastExact', case, tmp, fe_timeout)
            en = run_worker('EnumerationAsk', case, tmp, enum_timeout)
            if 'time' in fe and ('time' in en or 'timeout' in en):
                et = en.get('time', en.get('timeout'))
                ratio = ('%.1fx' if 'time' in en else '>%.0fx') % (et / max(fe['time'], 1e-9))
            else:
                ratio = '-'
            target, ok = verdict(case, fe, en)
            route = fe.get('stats', {}).get('route', '-') if 'stats' in fe else '-'
            inner = '%s / %s' % tuple('%.3f' % r['infer'] if 'infer' in r else '-' for r in (en, fe))
            row = (
                case['name'],
                fmt_time(en),
                fmt_time(fe),
                ratio,
                inner,
                route,
                compare(fe, en),
                THESIS.get(case['name'], ''),
                target,
                ok,
            )
            rows.append((row, fe, en, case))
            print(
                '  %-28s EA %-9s FE %-9s %-8s %-15s %-13s %s %s'
                % (row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[9]),
                flush=True,
            )
            for label, r in (('FastExact', fe), ('EnumerationAsk', en)):
                if 'error' in r:
                    print('      %s: %s' % (label, r['error']), flush=True)
    widths = [max(len(str(r[0][i])) for r in rows + [(header,)]) for i in range(len(header))]
    line = '  '.join('%-*s' % (w, h) for w, h in zip(widths, header))
    print()
    print(line)
    print('-' * len(line))
    for row, _, _, _ in rows:
        print('  '.join('%-*s' % (w, c) for w, c in zip(widths, row)))
    print()
    print(
        'targets: final-500-open3 FE <= 0.5 s; final-5000-open3 FE <= 5 s; >= 20x faster than EnumerationAsk '
        'where it takes >= 1 s; every pracmln example FE <= 1.5x EnumerationAsk.'
    )
    print('"timeout" counts as the timeout for the ratio (a lower bound); "EA NaN": EnumerationAsk overflowed.')
    print(
        'times are MLNQuery.run() (pracmln materialize + ground + inference; the targets use these),'
        ' the best of up to %d runs within %.0f s; "run() EA/FE" is Inference.run() alone.' % (REPEATS, REPEAT_FOR)
    )
    for _, fe, _, case in rows:
        if 'stats' in fe:
            s = fe['stats']
            print(
                '  %-28s components=%s ground_formulas=%s combinations=%s split_formulas=%s '
                'definitions=%s ln Z=%s'
                % (
                    case['name'],
                    s.get('components'),
                    s.get('ground_formulas'),
                    s.get('combinations'),
                    s.get('split_formulas', 0),
                    s.get('definitions', 0),
                    s.get('log_partition'),
                )
            )
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(
                [
                    {
                        'case': c['name'],
                        'fastexact': {k: v for k, v in fe.items() if k != 'results'},
                        'enumeration': {k: v for k, v in en.items() if k != 'results'},
                        'row': r,
                    }
                    for r, fe, en, c in rows
                ],
                f,
                indent=1,
            )
    misses = [r[0][0] for r in rows if r[0][9] == 'MISS']
    print(
        '\n%d PASS, %d MISS%s'
        % (sum(r[0][9] == 'PASS' for r in rows), len(misses), (': ' + ', '.join(misses)) if misses else '')
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
