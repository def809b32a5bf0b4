"""The worlds bundled with pcnav (``pcnav list``), installed as pcnav.worlds:
``pcnav run --world M104`` finds M104.toml here."""
