"""Running the experiment: trials where the learning core meets the simulator
(``trial``), what they leave behind (``records``), the results store (``store``), the
results folder (``folder``), where trials and a study's other units run (``backend``),
sweeps over worlds x budgets x trials (``sweep``) and the store of a study's units that
are not trials (``units``)."""
