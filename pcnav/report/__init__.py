"""Output: tables (``tables``), world drawings (``plots``), a sweep's figures
(``figures``) and animations (``animation``). Imports neither the simulator nor the
experiment: it draws what it is given."""
