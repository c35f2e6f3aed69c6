// tcc-hil dashboard: polls the bench's own server (/api/samples, a few times a second) and draws four uPlot
// strip charts; the controls POST to /api/control, which sends BENCH_Control on the bench's bus.
// Only the server's own paths are used: no CDN, no external URL (tests/test_dashboard.py checks it).
"use strict";
(function () {
  const FIELDS = ["t_s", "slip_rpm", "target_slip_rpm", "pressure_true_bar", "pressure_est_bar",
    "pressure_pred_bar", "pressure_luen_bar", "duty_pct", "mode", "observer_status", "rejected"];
  const BAND_BAR = 0.1;  // the ±0.1 bar band around the truth (the bench's accuracy target)
  const POLL_MS = 250;
  const CHART_HEIGHT = 190;  // px of plot area and axes; the legend below it
  const data = Object.fromEntries(FIELDS.map((f) => [f, []]));
  data.band_low = [];
  data.band_high = [];
  let since = null;
  let meta = {history: 12000, modes: {}, observer_statuses: {}, controls: null};
  let windowS = 30;
  window.__samples = 0;  // samples received so far (the browser test reads it)
  window.__polls = 0;

  const stepped = uPlot.paths.stepped({align: 1});
  const line = (label, stroke, extra) => Object.assign({label, stroke, width: 1.5, spanGaps: false}, extra || {});
  const x = {label: "t [s]", value: (u, v) => (v == null ? "-" : v.toFixed(2))};
  // x: run time in s, as the legend says; an empty right axis keeps the x axes aligned with the state chart's
  const axes = (yLabel) => [{}, {label: yLabel, size: 60}, {side: 1, size: 50, values: () => [], grid: {show: false}}];

  const chartSpecs = {
    "chart-slip": {
      series: [x, line("slip [rpm]", "#1565c0"), line("target [rpm]", "#212121", {dash: [6, 4]})],
      axes: axes("rpm"),
      columns: ["slip_rpm", "target_slip_rpm"],
    },
    "chart-pressure": {
      series: [x, line("true [bar]", "#212121", {width: 2}),
        line("true -0.1", "rgba(0,0,0,0.25)", {width: 0.5}), line("true +0.1", "rgba(0,0,0,0.25)", {width: 0.5}),
        line("robust est [bar]", "#c62828"), line("predictor [bar]", "#2e7d32"),
        line("Luenberger [bar]", "#ef6c00")],
      bands: [{series: [3, 2], fill: "rgba(33,33,33,0.10)"}],
      axes: axes("bar"),
      scales: {y: {range: (u, dataMin, dataMax) => pressureRange(u, dataMin, dataMax)}},
      columns: ["pressure_true_bar", "band_low", "band_high", "pressure_est_bar", "pressure_pred_bar",
        "pressure_luen_bar"],
    },
    "chart-duty": {
      series: [x, line("duty [%]", "#6a1b9a")],
      axes: axes("%"),
      columns: ["duty_pct"],
    },
    "chart-state": {
      series: [x,
        line("TCC mode", "#1565c0", {paths: stepped,
          value: (u, v) => (v == null ? "-" : `${v} ${meta.modes[v] || ""}`)}),
        line("observer status", "#c62828", {paths: stepped,
          value: (u, v) => (v == null ? "-" : `${v} ${meta.observer_statuses[v] || ""}`)}),
        line("E2E rejects", "#616161", {scale: "n", paths: stepped})],
      axes: [{label: "t [s]"}, {label: "mode / status", size: 60, splits: () => [0, 1, 2, 3, 4]},
        {label: "rejects", scale: "n", side: 1, size: 50, grid: {show: false}}],
      scales: {y: {range: [-0.2, 4.2]}},
      columns: ["mode", "observer_status", "rejected"],
    },
  };

  // The pressure axis spans the 1st..99th percentile of the window's pressures (padded), so a start or fail-safe
  // transient (-1.9 bar: clutch released) does not hide the 0.1 bar errors; "full range" shows everything.
  function pressureRange(u, dataMin, dataMax) {
    if (dataMin == null || dataMax == null) return [-0.5, 1.5];
    if (document.getElementById("pressure-full").checked) return [dataMin - 0.1, dataMax + 0.1];
    const values = [];
    for (const i of [1, 4, 5, 6]) {
      for (const v of u.data[i]) if (v != null) values.push(v);
    }
    values.sort((a, b) => a - b);
    const lo = values[Math.floor(0.01 * (values.length - 1))];
    const hi = values[Math.ceil(0.99 * (values.length - 1))];
    const pad = Math.max(0.15, 0.1 * (hi - lo));
    return [lo - pad, hi + pad];
  }

  const charts = {};
  function width(el) {
    return Math.max(300, el.clientWidth - 4);
  }
  for (const [id, spec] of Object.entries(chartSpecs)) {
    const el = document.getElementById(id);
    const opts = {width: width(el), height: CHART_HEIGHT, series: spec.series, axes: spec.axes, bands: spec.bands,
      scales: Object.assign({x: {time: false}}, spec.scales || {}), legend: {live: true}};
    charts[id] = new uPlot(opts, [[], ...spec.columns.map(() => [])], el);
  }
  window.__charts = Object.keys(charts).length;
  window.addEventListener("resize", () => {
    for (const [id, chart] of Object.entries(charts)) {
      chart.setSize({width: width(document.getElementById(id)), height: CHART_HEIGHT});
    }
  });

  function firstIndexAtOrAfter(t, tMin) {
    let lo = 0, hi = t.length;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (t[mid] < tMin) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

  function redraw() {
    const t = data.t_s;
    if (!t.length) return;
    const start = firstIndexAtOrAfter(t, t[t.length - 1] - windowS);
    for (const [id, spec] of Object.entries(chartSpecs)) {
      charts[id].setData([t.slice(start), ...spec.columns.map((c) => data[c].slice(start))]);
    }
  }

  function append(columns) {
    const n = columns.t_s.length;
    for (const f of FIELDS) {
      const src = columns[f];
      for (let i = 0; i < n; i++) data[f].push(src[i]);
    }
    for (let i = 0; i < n; i++) {
      const p = columns.pressure_true_bar[i];
      data.band_low.push(p == null ? null : p - BAND_BAR);
      data.band_high.push(p == null ? null : p + BAND_BAR);
    }
    const excess = data.t_s.length - meta.history;
    if (excess > 0) {
      for (const key of Object.keys(data)) data[key].splice(0, excess);
    }
    window.__samples += n;
  }

  const fmt = (v, digits) => (v == null ? "-" : Number(v).toFixed(digits));
  function showStatus(now, stale) {
    const el = document.getElementById("status");
    el.classList.toggle("stale", stale);
    if (stale) {
      el.textContent = `no answer from the bench (the run has ended?)  samples ${window.__samples}`;
      return;
    }
    const err = now.pressure_true_bar == null || now.pressure_est_bar == null ? null
      : now.pressure_est_bar - now.pressure_true_bar;
    el.textContent = `t ${fmt(now.t_s, 1)}${meta.duration_s ? "/" + meta.duration_s : ""} s  gear ${now.gear ?? "-"}  ` +
      `slip ${fmt(now.slip_rpm, 1)}/${fmt(now.target_slip_rpm, 1)} rpm  duty ${fmt(now.duty_pct, 1)} %  ` +
      `p ${fmt(now.pressure_true_bar, 3)} est ${fmt(now.pressure_est_bar, 3)} (${err == null ? "-" : (err >= 0 ? "+" : "") + err.toFixed(3)}) bar  ` +
      `${now.mode ?? "-"} ${now.observer_status ?? "-"}  rejects ${now.rejected}  samples ${window.__samples}`;
    if (now.overrides) {  // the newest BENCH_Control frame on the bus, from this page or any other sender
      const parts = Object.entries(now.overrides).map(([k, v]) => `${k} = ${Number(v).toFixed(k === "gear" ? 0 : 1)}`);
      document.getElementById("bus-overrides").textContent =
        `on the bus: ${parts.length ? parts.join(", ") : "all released (scenario profiles)"}`;
    }
  }

  async function poll() {
    try {
      const query = since == null ? "" : `?since=${since}`;
      const reply = await fetch(`/api/samples${query}`, {cache: "no-store"});
      if (!reply.ok) throw new Error(`HTTP ${reply.status}`);
      const body = await reply.json();
      if (body.columns.t_s.length) {
        append(body.columns);
        since = body.last_t_s;
        redraw();
      }
      window.__polls += 1;
      showStatus(body.now, false);
      setTimeout(poll, POLL_MS);
    } catch (e) {
      showStatus(null, true);
      setTimeout(poll, 1000);
    }
  }

  function describe(overrides) {
    const parts = Object.entries(overrides).map(([k, v]) => `${k} = ${v}`);
    return `overrides: ${parts.length ? parts.join(", ") : "none"}`;
  }

  async function sendControl(change) {
    const note = document.getElementById("overrides");
    try {
      const reply = await fetch("/api/control", {method: "POST", headers: {"Content-Type": "application/json"},
        body: JSON.stringify(change)});
      const body = await reply.json();
      if (!reply.ok) throw new Error(body.error || `HTTP ${reply.status}`);
      note.classList.remove("error");
      note.textContent = describe(body.overrides);
    } catch (e) {
      note.classList.add("error");
      note.textContent = `not sent: ${e.message}`;
    }
  }

  function setUpControls() {
    const form = document.getElementById("control-form");
    if (!meta.controls) {
      document.getElementById("controls-off").hidden = false;
      for (const el of form.elements) el.disabled = true;
      return;
    }
    for (const [field, range] of Object.entries(meta.controls)) {
      const input = document.getElementById(`ctl-${field}`);
      if (input) {
        input.min = range.min;
        input.max = range.max;
        input.title = `${range.min} to ${range.max} ${range.unit || ""}`;
      }
    }
    form.addEventListener("click", (ev) => {
      const set = ev.target.dataset.set, free = ev.target.dataset.free;
      if (set) {
        const value = document.getElementById(`ctl-${set}`).value;
        if (value !== "") sendControl({[set]: Number(value)});
      } else if (free) {
        sendControl({[free]: null});
      }
    });
    form.addEventListener("submit", (ev) => ev.preventDefault());
    document.getElementById("release").addEventListener("click", () => sendControl({release: true}));
    if (meta.overrides) document.getElementById("overrides").textContent = describe(meta.overrides);
  }

  document.getElementById("pressure-full").addEventListener("change", redraw);
  document.getElementById("window-s").addEventListener("change", (ev) => {
    windowS = Number(ev.target.value);
    redraw();
  });

  fetch("/api/meta", {cache: "no-store"}).then((r) => r.json()).then((m) => {
    meta = m;
    setUpControls();
    poll();
  }).catch(() => {
    showStatus(null, true);
  });
})();
