"""sim_eval: a pybullet kitchen that reruns the thesis evaluation (section 7.1).

The kitchen: :mod:`~sim_eval.geometry` (its layout as data), :mod:`~sim_eval.tables`
(thesis tables 7.1 and 7.2), :mod:`~sim_eval.sampling` (kitchens drawn per seed),
:mod:`~sim_eval.world` and :mod:`~sim_eval.robot` (pybullet), :mod:`~sim_eval.plans`
(CRAM-like plans that write real-format logs) and :mod:`~sim_eval.strategies` (what
the robot tries: the memory's completions or the baselines').

The evaluation: :mod:`~sim_eval.protocol` (training, then tests, one CSV row per
object), :mod:`~sim_eval.experiment` (several seeds side by side),
:mod:`~sim_eval.csv_files`, :mod:`~sim_eval.statistics` (table 7.3 and the success
prediction, paired and bootstrapped), :mod:`~sim_eval.baselines`,
:mod:`~sim_eval.report`, :mod:`~sim_eval.timing` (table 7.4),
:mod:`~sim_eval.cross_validation` (held-out kitchens), :mod:`~sim_eval.known_laws`
(goals under known probability laws) and :mod:`~sim_eval.cli` (``robot-memory sim``).
"""
