"""Package data, not code: the CAN database ``tcc_hil.dbc``, installed as ``tcc_can.dbc`` (pyproject.toml)."""
