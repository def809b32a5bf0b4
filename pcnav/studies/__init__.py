"""Studies beyond Table I, each on top of the experiment layer: the path-matrix property
(``detours``), replay strategies against the budget (``budget_curve``), odometry noise
(``noise_sweep``), robots stuck after replay (``stuck``), paired comparisons of two
sweeps (``compare``) and pcnav against deep RL (``compare_rl``). The study contract
(``contract``) runs a study on the shared sweeps and unit store: budget_curve and
compare_rl keep it."""
