"""queries: what a robot plan asks its memory (thesis 4.6, 6.3)."""
import pracmln_fastexact  # noqa: F401  (applies the pracmln compatibility layer)
