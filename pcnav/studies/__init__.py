"""Studies beyond Table I, each on top of the experiment layer: the path-matrix property
(``detours``), replay strategies against the budget (``budget_curve``), odometry noise
(``noise_sweep``), robots stuck after replay (``stuck``) and paired comparisons of two
sweeps (``compare``)."""
