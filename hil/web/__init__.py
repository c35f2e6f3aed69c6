"""Package data, not code: the dashboard's page (index.html, dashboard.js, dashboard.css) and the vendored
charting library uPlot (uPlot.iife.min.js, uPlot.min.css, its MIT licence uPlot.LICENSE; VENDORED.md), served
by ``hil.core.dashboard`` and installed as ``hil.web`` (pyproject.toml)."""
