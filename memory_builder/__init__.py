"""memory_builder: CRAM plan logs to a lifelong-learned MLN memory (thesis 4.3, 4.6, 6.2)."""
import pracmln_fastexact  # noqa: F401  (applies the pracmln compatibility layer)
