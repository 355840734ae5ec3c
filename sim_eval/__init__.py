"""sim_eval: a pybullet kitchen that reruns the thesis evaluation (section 7.1)."""
