"""Running the experiment: trials where the learning core meets the simulator
(``trial``), what they leave behind (``records``), the results store (``store``), the
results folder (``folder``), where trials run (``backend``) and sweeps over worlds x
budgets x trials (``sweep``)."""
