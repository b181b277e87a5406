// The Pareto front page (pipeline/report/front_page.py embeds this script, the data and plotly.js).
// It draws what the data holds; the only arithmetic is filtering and scaling for display.
// window.frontPage is the page's interface for tests and for the browser console.
(function () {
  "use strict";
  const t0 = performance.now();
  const D = JSON.parse(document.getElementById("front-data").textContent);
  const N = D.n;
  const OBJ = D.objectives;
  const DES = D.design_variables;
  const COL = {};
  D.columns.forEach((c) => { COL[c.name] = c; });
  const toNumber = (v) => (typeof v === "string" ? Number(v) : v);
  const V = {};
  D.columns.forEach((c) => {
    V[c.name] = c.numeric ? D.values[c.name].map(toNumber) : D.values[c.name];
  });
  const ORDER = [
    ...DES,
    ...OBJ,
    ...D.columns.filter((c) => c.role === "output").map((c) => c.name),
  ];

  // ------------------------------------------------------------------ formatting
  const unitOf = (name) => (COL[name] ? COL[name].unit : "");
  const label = (name) => (unitOf(name) ? `${name} [${unitOf(name)}]` : name);
  function short(v) {
    if (typeof v !== "number") return String(v);
    if (!Number.isFinite(v) || v === 0) return String(v);
    const a = Math.abs(v);
    return a >= 1e5 || a < 1e-3 ? v.toExponential(5) : String(Number(v.toPrecision(6)));
  }
  // the shortest text that reads back as the same double (exponent below 1e-4)
  function full(v) {
    if (typeof v !== "number" || !Number.isFinite(v) || v === 0) return String(v);
    const a = Math.abs(v);
    return a < 1e-4 || a >= 1e16 ? v.toExponential() : String(v);
  }
  function tomlFloat(v) {
    if (Number.isNaN(v)) return "nan";
    if (!Number.isFinite(v)) return v > 0 ? "inf" : "-inf";
    const s = full(v);
    return /^-?\d+$/.test(s) ? `${s}.0` : s;
  }
  const tomlString = (s) => `"${String(s).replace(/\\/g, "\\\\").replace(/"/g, '\\"')}"`;
  const escapeHtml = (s) =>
    String(s).replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;");

  // ------------------------------------------------------------------ designs and marks
  // A key names a design: i >= 0 is front.csv row i; -1 - k is EXTRA[k], a marked design
  // that is not a front row (a paper optimum the front does not contain).
  const EXTRA = [];
  const rowMarks = {}; // row -> labels of the marks on it
  const MARKS = []; // {group, label, short, key}
  D.picks.concat(D.references).forEach((m) => {
    let key;
    if (m.row !== null && m.row !== undefined) {
      key = m.row;
      (rowMarks[key] = rowMarks[key] || []).push(m.label);
    } else {
      EXTRA.push({ label: m.label, values: m.values });
      key = -EXTRA.length;
    }
    MARKS.push({ group: m.group, label: m.label, short: m.short || "", key: key });
  });
  const valueOf = (key, name) =>
    key >= 0 ? V[name][key] : EXTRA[-1 - key].values[name];
  function titleOf(key) {
    if (key < 0) return `${EXTRA[-1 - key].label} (not a row of ${D.source})`;
    const marks = rowMarks[key] ? `: ${rowMarks[key].join(", ")}` : "";
    return `${D.source} row ${key}${marks}`;
  }
  function hoverOf(key) {
    const lines = [`<b>${escapeHtml(titleOf(key))}</b>`];
    ORDER.forEach((name) => {
      const v = valueOf(key, name);
      if (v === undefined || v === null) return;
      const u = unitOf(name) ? ` ${unitOf(name)}` : "";
      const b = COL[name].role === "objective";
      lines.push(`${b ? "<b>" : ""}${name} = ${short(v)}${u}${b ? "</b>" : ""}`);
    });
    return lines.join("<br>");
  }
  const HOVER = new Array(N);
  for (let i = 0; i < N; i++) HOVER[i] = hoverOf(i);

  // ------------------------------------------------------------------ state
  const state = {
    colour: D.colour,
    limits: {}, // column -> {lo, hi} (null: no limit)
    shown: [],
    selected: null,
  };
  function passes(i) {
    for (const name in state.limits) {
      const { lo, hi } = state.limits[name];
      const v = V[name][i];
      if (lo !== null && !(v >= lo)) return false;
      if (hi !== null && !(v <= hi)) return false;
    }
    return true;
  }
  function applyFilters() {
    const shown = [];
    for (let i = 0; i < N; i++) if (passes(i)) shown.push(i);
    state.shown = shown;
  }

  // ------------------------------------------------------------------ views
  const VIEWS = [];
  if (OBJ.length >= 3) VIEWS.push({ id: "view-3d", axes: OBJ.slice(0, 3), is3d: true });
  for (let a = 0; a < OBJ.length; a++) {
    for (let b = a + 1; b < OBJ.length; b++) {
      VIEWS.push({ id: `view-${OBJ[a]}-${OBJ[b]}`, axes: [OBJ[a], OBJ[b]], is3d: false });
    }
  }
  const container = document.getElementById("views");
  VIEWS.forEach((v) => {
    const div = document.createElement("div");
    div.className = "view";
    div.id = v.id;
    container.appendChild(div);
    v.div = div;
  });

  function extent(name) {
    // the full front and every mark, fixed: filtering removes points, it does not zoom
    const vals = V[name].filter(Number.isFinite);
    MARKS.forEach((m) => {
      const v = valueOf(m.key, name);
      if (Number.isFinite(v)) vals.push(v);
    });
    let lo = Math.min(...vals);
    let hi = Math.max(...vals);
    if (COL[name].log) {
      lo = Math.log10(lo);
      hi = Math.log10(hi);
    }
    const pad = hi > lo ? 0.04 * (hi - lo) : Math.abs(hi) * 0.05 || 1;
    return [lo - pad, hi + pad];
  }
  const EXTENT = {};
  OBJ.forEach((name) => { EXTENT[name] = extent(name); });

  function axis(name, is3d) {
    const log = COL[name].log;
    const decades = EXTENT[name][1] - EXTENT[name][0];
    const extra = {};
    // 3-D log axes: labels at powers of ten only (plotly adds 2 and 5 between)
    if (log && is3d) extra.dtick = Math.max(1, Math.round(decades / 5));
    return {
      ...extra,
      title: { text: label(name) },
      type: log ? "log" : "linear",
      range: EXTENT[name].slice(),
      autorange: false,
      exponentformat: log ? "power" : "B",
      zeroline: false,
      gridcolor: "#e6eaef",
    };
  }

  function colourScale() {
    const c = COL[state.colour];
    const raw = V[state.colour];
    const log = c.log;
    const values = log ? raw.map((v) => (v > 0 ? Math.log10(v) : NaN)) : raw;
    let cmin = log ? Math.log10(c.min) : c.min;
    let cmax = log ? Math.log10(c.max) : c.max;
    if (!(cmax > cmin)) { cmin -= 0.5; cmax += 0.5; }
    const colorbar = { title: { text: label(state.colour), side: "right" }, thickness: 14, len: 0.75 };
    if (log) {
      const ticks = [];
      for (let k = Math.ceil(cmin); k <= Math.floor(cmax); k++) ticks.push(k);
      colorbar.tickvals = ticks;
      colorbar.ticktext = ticks.map((k) => `10<sup>${k}</sup>`);
    }
    return { values, cmin, cmax, colorbar };
  }

  const STYLE = [
    { symbol: "diamond", color: "#111111", size2d: 11, size3d: 6 },
    { symbol: "square", color: "#1a9e3f", size2d: 11, size3d: 6 },
    { symbol: "x", symbol3d: "diamond-open", color: "#d62728", size2d: 12, size3d: 8 },
    { symbol: "cross", symbol3d: "square-open", color: "#ff7f0e", size2d: 12, size3d: 8 },
  ];
  const GROUPS = [];
  MARKS.forEach((m) => { if (!GROUPS.includes(m.group)) GROUPS.push(m.group); });

  function coords(view, keys) {
    const out = { x: [], y: [] };
    if (view.is3d) out.z = [];
    const names = ["x", "y", "z"];
    keys.forEach((k) => {
      view.axes.forEach((name, j) => out[names[j]].push(valueOf(k, name)));
    });
    return out;
  }

  function traces(view, scale, first) {
    const type = view.is3d ? "scatter3d" : "scatter";
    const shown = state.shown;
    const designs = Object.assign(coords(view, shown), {
      type: type,
      mode: "markers",
      name: "front designs",
      customdata: shown,
      text: shown.map((i) => HOVER[i]),
      hovertemplate: "%{text}<extra></extra>",
      marker: {
        size: view.is3d ? 2.6 : 5,
        opacity: view.is3d ? 0.85 : 0.8,
        color: shown.map((i) => scale.values[i]),
        colorscale: "Viridis",
        cmin: scale.cmin,
        cmax: scale.cmax,
        showscale: first,
        colorbar: scale.colorbar,
      },
      showlegend: first,
    });
    const out = [designs];
    GROUPS.forEach((g, gi) => {
      const marks = MARKS.filter((m) => m.group === g);
      const keys = marks.map((m) => m.key);
      const st = STYLE[gi % STYLE.length];
      const t = Object.assign(coords(view, keys), {
        type: type,
        mode: marks.some((m) => m.short) ? "markers+text" : "markers",
        name: `${g}${marks.length > 1 ? ` (${marks.length})` : ""}`,
        customdata: keys,
        text: marks.map((m) => m.short),
        hovertext: keys.map(hoverOf),
        hovertemplate: "%{hovertext}<extra></extra>",
        textposition: "top center",
        cliponaxis: false,
        textfont: { color: st.color, size: 12 },
        marker: {
          // scatter3d draws symbols as font glyphs: the open ones exist in every font
          symbol: view.is3d && st.symbol3d ? st.symbol3d : st.symbol,
          size: view.is3d ? st.size3d : st.size2d,
          color: st.color,
          line: { color: "#ffffff", width: view.is3d ? 0 : 1 },
        },
        showlegend: first,
      });
      out.push(t);
    });
    const sel = state.selected === null ? [] : [state.selected];
    out.push(
      Object.assign(coords(view, sel), {
        type: type,
        mode: "markers",
        name: "selected design",
        customdata: sel,
        hovertext: sel.map(hoverOf),
        hovertemplate: "%{hovertext}<extra></extra>",
        marker: {
          symbol: "circle-open",
          size: view.is3d ? 12 : 18,
          color: "#b0006e",
          line: { color: "#b0006e", width: 3 },
        },
        showlegend: first,
      })
    );
    return out;
  }

  function layout(view, first) {
    const common = {
      uirevision: "keep", // zoom, pan and the camera survive filtering and recolouring
      margin: view.is3d ? { l: 0, r: 0, t: 34, b: 0 } : { l: 70, r: 16, t: 34, b: 56 },
      title: {
        text: view.is3d
          ? "The front in 3-D (drag to rotate)"
          : `${view.axes[1]} vs ${view.axes[0]}`,
        font: { size: 14 },
        x: 0.02,
        xanchor: "left",
      },
      hovermode: "closest",
      hoverlabel: { font: { size: 11 }, align: "left" },
      showlegend: first,
      legend: { orientation: "h", x: 0, y: 0, xanchor: "left", yanchor: "bottom",
                itemsizing: "constant", bgcolor: "rgba(255,255,255,0.8)", font: { size: 11 } },
      paper_bgcolor: "#ffffff",
      plot_bgcolor: "#ffffff",
      font: { size: 12, color: "#1d2733" },
    };
    if (view.is3d) {
      common.scene = {
        xaxis: axis(view.axes[0], true),
        yaxis: axis(view.axes[1], true),
        zaxis: axis(view.axes[2], true),
        domain: { x: [0, 1], y: [0.13, 1] }, // the legend goes below
        aspectmode: "cube",
        camera: { eye: { x: 1.6, y: -1.6, z: 0.62 }, center: { x: 0.04, y: 0, z: -0.1 } },
      };
    } else {
      common.xaxis = axis(view.axes[0]);
      common.yaxis = axis(view.axes[1]);
    }
    return common;
  }

  const CONFIG = {
    displaylogo: false,
    responsive: true,
    modeBarButtonsToRemove: ["select2d", "lasso2d"],
    toImageButtonOptions: { format: "png", scale: 2 },
  };

  let rendering = Promise.resolve();
  let queued = false;
  function draw() {
    const scale = colourScale();
    rendering = Promise.all(
      VIEWS.map((v, i) => Plotly.react(v.div, traces(v, scale, i === 0), layout(v, i === 0), CONFIG))
    );
    return rendering;
  }
  function redraw() {
    // coalesce bursts of input events into one draw per frame
    if (queued) return rendering;
    queued = true;
    rendering = new Promise((resolve) => {
      requestAnimationFrame(() => {
        queued = false;
        draw().then(resolve);
      });
    });
    return rendering;
  }

  // ------------------------------------------------------------------ count
  function showCount() {
    const text = `${state.shown.length} of ${N} designs shown`;
    document.getElementById("count").textContent = text;
    document.getElementById("filter-count").textContent = text;
  }

  // ------------------------------------------------------------------ controls: colour
  const colourSelect = document.getElementById("colour");
  const colourable = [
    ...OBJ,
    ...D.columns.filter((c) => c.numeric && c.role === "output").map((c) => c.name),
    ...DES,
  ].filter((n) => COL[n].numeric);
  colourable.forEach((name) => {
    const o = document.createElement("option");
    o.value = name;
    o.textContent = `${label(name)}${COL[name].log ? " (log scale)" : ""}`;
    colourSelect.appendChild(o);
  });
  colourSelect.value = state.colour;
  colourSelect.addEventListener("change", () => {
    state.colour = colourSelect.value;
    redraw();
  });

  // ------------------------------------------------------------------ controls: filters
  const tbody = document.querySelector("#filters tbody");
  const INPUTS = {};
  function parseLimit(input) {
    const s = input.value.trim();
    input.classList.remove("invalid", "active");
    if (s === "") return null;
    const v = Number(s);
    if (!Number.isFinite(v)) {
      input.classList.add("invalid");
      return null;
    }
    input.classList.add("active");
    return v;
  }
  function readLimits() {
    const limits = {};
    D.filterable.forEach((name) => {
      const lo = parseLimit(INPUTS[name].lo);
      const hi = parseLimit(INPUTS[name].hi);
      if (lo !== null || hi !== null) limits[name] = { lo, hi };
    });
    state.limits = limits;
    applyFilters();
    showCount();
    return redraw();
  }
  D.filterable.forEach((name) => {
    const tr = document.createElement("tr");
    const c = COL[name];
    tr.innerHTML =
      `<td class="name" title="${escapeHtml(name)}: ${short(c.min)} to ${short(c.max)} on the front">` +
      `${escapeHtml(label(name))}</td><td></td><td></td>`;
    const boxes = {};
    ["lo", "hi"].forEach((which, j) => {
      const input = document.createElement("input");
      input.type = "text";
      input.inputMode = "decimal";
      input.id = `filter-${name}-${which === "lo" ? "min" : "max"}`;
      input.placeholder = short(which === "lo" ? c.min : c.max);
      input.setAttribute("aria-label", `${which === "lo" ? "minimum" : "maximum"} ${name}`);
      input.addEventListener("input", readLimits);
      tr.children[j + 1].appendChild(input);
      boxes[which] = input;
    });
    INPUTS[name] = boxes;
    tbody.appendChild(tr);
  });
  document.getElementById("reset-filters").addEventListener("click", () => {
    Object.values(INPUTS).forEach((b) => { b.lo.value = ""; b.hi.value = ""; });
    readLimits();
  });

  // ------------------------------------------------------------------ selection, snippet
  function snippet(key) {
    if (key === undefined) key = state.selected;
    if (key === null) return "";
    const s = D.snippet;
    const marks = key >= 0 && rowMarks[key] ? `: ${rowMarks[key].join(", ")}` : "";
    const name = key >= 0 ? `Pareto front row ${key}${marks}` : EXTRA[-1 - key].label;
    const objectives = OBJ.map((o) => {
      const u = unitOf(o) ? ` ${unitOf(o)}` : "";
      return `${o} = ${full(valueOf(key, o))}${u}`;
    });
    const width = Math.max(...DES.map((n) => n.length + 3 + tomlFloat(valueOf(key, n)).length));
    const lines = [
      `# ${key >= 0 ? `${D.source} row ${key} of ${N}${marks}` : titleOf(key)}`,
      ...objectives.map((o) => `#   ${o}`),
      `# For \`${s.command}\`: this table replaces [${s.table}] in ${s.config}.`,
      `[${s.table}]`,
      `label = ${tomlString(name)}`,
    ];
    DES.forEach((n) => {
      const text = `${n} = ${tomlFloat(valueOf(key, n))}`;
      const u = unitOf(n);
      lines.push(u ? `${text.padEnd(width)}   # ${u}` : text);
    });
    return lines.join("\n") + "\n";
  }
  function snippetFilename(key) {
    if (key === undefined) key = state.selected;
    const tag = key >= 0 ? `row${key}` : `${EXTRA[-1 - key].label.replace(/[^A-Za-z0-9]+/g, "_")}`;
    return `${D.snippet.table}_${tag}.toml`;
  }
  function showSelection() {
    const key = state.selected;
    const title = document.getElementById("selected-title");
    const table = document.getElementById("selected-values");
    const button = document.getElementById("download");
    if (key === null) {
      title.textContent = "Click a point to select a design.";
      table.innerHTML = "";
      document.getElementById("snippet").textContent = "";
      button.disabled = true;
      return;
    }
    button.disabled = false;
    title.textContent = titleOf(key);
    const groups = [
      ["design variables", DES],
      ["objectives", OBJ],
      ["other outputs", ORDER.filter((n) => !DES.includes(n) && !OBJ.includes(n))],
    ];
    let html = "";
    groups.forEach(([g, names]) => {
      const rows = names
        .map((n) => [n, valueOf(key, n)])
        .filter(([, v]) => v !== undefined && v !== null);
      if (!rows.length) return;
      html += `<tr class="group"><td colspan="3">${g}</td></tr>`;
      rows.forEach(([n, v]) => {
        html += `<tr><td>${escapeHtml(n)}</td><td class="v">${escapeHtml(full(v))}</td>` +
          `<td class="u">${escapeHtml(unitOf(n))}</td></tr>`;
      });
    });
    table.innerHTML = html;
    document.getElementById("snippet").textContent = snippet(key);
  }
  function select(key) {
    key = Number(key);
    if (!(key >= 0 ? key < N : -1 - key < EXTRA.length) || !Number.isInteger(key)) {
      throw new Error(`no design ${key}`);
    }
    state.selected = key;
    showSelection();
    return redraw();
  }
  function download() {
    if (state.selected === null) return null;
    const text = snippet();
    const blob = new Blob([text], { type: "application/toml" });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = snippetFilename();
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
    return a.download;
  }
  document.getElementById("download").addEventListener("click", download);
  document.getElementById("snippet-hint").innerHTML =
    `Click any point in any view to select it. The snippet sets the design of ` +
    `<code>${escapeHtml(D.snippet.command)}</code>: replace the ` +
    `<code>[${escapeHtml(D.snippet.table)}]</code> table of ` +
    `<code>${escapeHtml(D.snippet.config)}</code> with it. Values have full precision.`;

  // ------------------------------------------------------------------ header
  document.getElementById("subtitle").textContent =
    `· from ${D.source}${D.picks_source ? ` and ${D.picks_source}` : ""}; ` +
    `rows count from 0, as pandas.read_csv(..., comment="#") does; plotly.js ` +
    `${D.plotly_version}, embedded.`;
  document.getElementById("provenance").textContent = D.provenance.join("\n");

  // ------------------------------------------------------------------ start
  const pseudo = MARKS.find((m) => /pseudo/.test(m.group));
  state.selected = pseudo ? pseudo.key : MARKS.length ? MARKS[0].key : N > 0 ? 0 : null;
  applyFilters();
  showCount();
  showSelection();
  const ready = draw().then(() => {
    VIEWS.forEach((v) => {
      v.div.on("plotly_click", (e) => {
        if (!e || !e.points || !e.points.length) return;
        const key = e.points[0].customdata;
        if (key !== undefined && key !== null) select(key);
      });
    });
    api.loadMs = performance.now(); // since the navigation started: parsing included
    api.drawMs = performance.now() - t0; // this script: data, hover texts, the four views
    api.ready = true;
  });

  const api = {
    ready: false,
    loadMs: null,
    drawMs: null,
    total: N,
    views: VIEWS.map((v) => v.id),
    shownCount: () => state.shown.length,
    shownRows: () => state.shown.slice(),
    setLimit: (column, which, value) => {
      const box = INPUTS[column][which === "max" ? "hi" : "lo"];
      box.value = value === null || value === undefined ? "" : String(value);
      return readLimits();
    },
    colourBy: (column) => {
      colourSelect.value = column;
      state.colour = column;
      return redraw();
    },
    select: select,
    selected: () => state.selected,
    snippet: snippet,
    snippetFilename: snippetFilename,
    download: download,
    whenReady: () => ready,
    idle: () => rendering,
  };
  window.frontPage = api;
})();
