"""sim_eval: a pybullet kitchen that reruns the thesis evaluation (section 7.1)."""
import pracmln_fastexact  # noqa: F401  (applies the pracmln compatibility layer)
