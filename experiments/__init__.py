"""The experiment configs bundled with pcnav (``pcnav list``), installed as
pcnav.experiments: ``pcnav run table1`` runs table1.toml here."""
