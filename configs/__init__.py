"""Package data, not code: the default configuration, actuator models, scenarios and batch plans, installed
as ``hil.configs`` (pyproject.toml); found with ``importlib.resources`` (``hil.core.config_loader``)."""
