"use strict";
// The viewer of `rigidity view` (models/src/view): reads the scene inlined in the page, draws it
// on a canvas and animates the chosen mode as x + A sin(wt) u. The URL's hash sets the state
// (#mode=1&field=0&phase=0.25&pause=1&amp=0.2), and window.rigidityView reports what was drawn.
(function () {
  const errors = [];
  window.addEventListener("error", (e) => errors.push(String(e.message)));
  const T0 = performance.now();
  const timings = {};
  const S = JSON.parse(document.getElementById("scene").textContent);
  timings.parse = performance.now() - T0;

  // ---- data -------------------------------------------------------------------------------
  function bytes(b64) {
    const s = atob(b64 || "");
    const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u.buffer;
  }
  const f32 = (b) => new Float32Array(bytes(b));
  const i32 = (b) => new Int32Array(bytes(b));
  const dim = S.dim, n = S.n_points;
  const rest = Float64Array.from(f32(S.points));
  const bars = i32(S.bars);
  const nBars = bars.length / 4;
  const offs = i32(S.polygon_offsets), corners = i32(S.polygon_corners);
  const nPolys = offs.length - 1;
  const radii = S.radii ? f32(S.radii) : null;
  const box = S.box;
  const fields = S.fields.map((f) => ({ name: f.name, v: f32(f.values) }));
  const modes = S.modes.map((m) => ({ name: m.name, eigenvalue: m.eigenvalue, u: f32(m.u) }));
  const families = S.families.map((f) => {
    const t = i32(f.targets);
    const count = f.elements === "bars" ? nBars : nPolys;
    const rowOf = new Int32Array(count).fill(-1);
    for (let k = 0; k < t.length; k++) rowOf[t[k]] = f.first + k;
    return Object.assign({}, f, { t, rowOf });
  });
  const pinned = new Set(S.pinned), rattlers = new Set(S.rattlers);
  timings.decode = performance.now() - T0 - timings.parse;

  // Shifts of periodic images: a1 = (lx, 0), a2 = (gamma ly, ly).
  const shiftX = (sx, sy) => (box ? sx * box.lx + sy * box.gamma * box.ly : 0);
  const shiftY = (sx, sy) => (box ? sy * box.ly : 0);

  // A typical length: the mean bar length, or the spacing of the points.
  const scaleLength = (function () {
    let s = 0, k = 0;
    for (let b = 0; b < nBars; b++) {
      const i = bars[4 * b], j = bars[4 * b + 1];
      let d2 = 0;
      for (let c = 0; c < dim; c++) {
        let d = rest[dim * j + c] - rest[dim * i + c];
        if (c === 0) d += shiftX(bars[4 * b + 2], bars[4 * b + 3]);
        if (c === 1) d += shiftY(bars[4 * b + 2], bars[4 * b + 3]);
        d2 += d * d;
      }
      s += Math.sqrt(d2); k++;
    }
    if (k > 0 && s > 0) return s / k;
    const [lo, hi] = extent(rest);
    const span = Math.max(...hi.map((h, c) => h - lo[c]), 1e-12);
    return span / Math.max(1, Math.sqrt(n));
  })();

  function extent(x) {
    const lo = Array(dim).fill(Infinity), hi = Array(dim).fill(-Infinity);
    for (let p = 0; p < n; p++)
      for (let c = 0; c < dim; c++) {
        lo[c] = Math.min(lo[c], x[dim * p + c]);
        hi[c] = Math.max(hi[c], x[dim * p + c]);
      }
    return [lo, hi];
  }

  // ---- state ------------------------------------------------------------------------------
  const hash = new URLSearchParams(location.hash.slice(1));
  const num = (k, d) => (hash.has(k) && isFinite(+hash.get(k)) ? +hash.get(k) : d);
  const state = {
    mode: Math.min(num("mode", modes.length ? 0 : -1), modes.length - 1),
    field: Math.min(num("field", 0), fields.length - 1),
    amp: num("amp", 0.25),
    paused: hash.get("pause") === "1",
    phase: num("phase", 0) * 2 * Math.PI,
    images: hash.get("images") !== "0",
    rot: [1, 0, 0, 0, 1, 0, 0, 0, 1],
    zoom: 1, panX: 0, panY: 0,
  };
  const view = { frames: 0, firstFrameMs: null, lastFrameMs: null, errors, phase: 0, ready: false, timings };
  window.rigidityView = view;
  const X = new Float64Array(rest.length);

  function positions() {
    const m = state.mode >= 0 ? modes[state.mode] : null;
    const a = m ? state.amp * scaleLength * Math.sin(state.phase) : 0;
    for (let k = 0; k < rest.length; k++) X[k] = rest[k] + (m ? a * m.u[k] : 0);
    view.phase = state.phase;
  }

  // ---- layout -----------------------------------------------------------------------------
  document.body.innerHTML =
    '<div id="app"><div id="stage"><canvas id="canvas"></canvas><div id="tip"></div>' +
    '<div id="legend"></div></div><aside id="side"></aside></div>';
  const canvas = document.getElementById("canvas");
  const ctx = canvas.getContext("2d");
  const tip = document.getElementById("tip");
  const side = document.getElementById("side");
  const legend = document.getElementById("legend");

  const R = S.report || {};
  const fmt = (x) => (x === null || x === undefined ? "\u2014" : Number.isInteger(x) && Math.abs(x) < 1e15 ? String(x) : typeof x === "number" ? (Math.abs(x) >= 1e-3 && Math.abs(x) < 1e4 || x === 0 ? +x.toPrecision(5) + "" : x.toExponential(3)) : String(x));
  const gap = (g) => (g.gap_infinite ? "exact zeros" : (g.bracketed ? "at least " : "") + fmt(g.gap) + (g.clear ? "" : ", NOT CLEAR"));
  const counted = (count, g) => fmt(count) + (g && (g.gap_infinite || g.gap !== null) ? " (gap " + gap(g) + ")" : "");
  const esc = (s) => String(s).replace(/[&<>]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;" })[c]);
  function summaryTable() {
    const z = R.zero_modes || {}, so = R.second_order || {}, tol = R.tolerances || {};
    const rows = [
      [S.kind === "voronoi" ? "cell centres" : "points", S.dots + (dim === 3 ? " (3D)" : "")],
      ["method", R.method], ["N_dof", R.n_dof], ["M", R.n_constraints],
      ["N0", counted(z.rigidity, tol.rigidity)],
      ["N_s", counted(z.self_stresses, tol.self_stresses)],
      ["trivial / nontrivial", fmt(z.trivial) + " / " + fmt(z.nontrivial)],
      ["Hessian zeros", tol.hessian ? counted(z.hessian, tol.hessian) : "\u2014"],
      ["Gram zeros", tol.gram ? counted(z.gram, tol.gram) : "\u2014"],
      ["prestress zeros", tol.prestress ? counted(z.prestress, tol.prestress) : "\u2014"],
      ["second order", '<span class="verdict">' + esc(so.verdict) + "</span>" + (so.exact ? " (exact)" : " (numerical)")],
      ["energetic case", R.energetic_case], ["G", fmt(R.shear_modulus)], ["p", fmt(R.pressure)],
      ["E", fmt(R.energy)], ["max force", fmt(R.max_force)],
    ];
    let h = "<table>" + rows.map((r) => "<tr><td>" + r[0] + "</td><td>" + (r[0] === "second order" ? r[1] : esc(r[1] === undefined ? "\u2014" : r[1])) + "</td></tr>").join("") + "</table>";
    if (so.note) h += "<div>" + esc(so.note) + "</div>";
    (R.flags || []).forEach((f) => (h += '<div class="flag">' + esc(f) + "</div>"));
    return h;
  }
  const modeLabel = (m) => m.name + (m.eigenvalue === null || m.eigenvalue === undefined ? "" : " (\u03bb = " + fmt(m.eigenvalue) + ")");
  side.innerHTML =
    "<h1>" + esc(S.kind) + "</h1>" + summaryTable() +
    '<label for="field">colour by</label><select id="field">' +
    fields.map((f, k) => '<option value="' + k + '">' + esc(f.name) + "</option>").join("") + "</select>" +
    '<label for="mode">mode</label><select id="mode"><option value="-1">none</option>' +
    modes.map((m, k) => '<option value="' + k + '">' + esc(modeLabel(m)) + "</option>").join("") + "</select>" +
    '<label for="amp">amplitude A (mean bar lengths): <span id="ampv"></span></label>' +
    '<input id="amp" type="range" min="0" max="1" step="0.01">' +
    '<button id="play"></button> <button id="svg" title="the picture as it is now, as a vector figure">save SVG</button>' +
    (box ? ' <label><input id="images" type="checkbox"> periodic images</label>' : "") +
    (S.summary ? "<details><summary>the analysis's summary</summary><pre>" + esc(S.summary) + "</pre></details>" : "") +
    '<p style="color:#777">drag: ' + (dim === 3 ? "turn" : "pan") + "; wheel: zoom; hover: an element's values</p>";
  const $ = (id) => document.getElementById(id);
  $("field").value = state.field;
  $("mode").value = state.mode;
  $("amp").value = state.amp;
  const syncControls = () => {
    $("ampv").textContent = state.amp.toFixed(2);
    $("play").textContent = state.paused ? "play" : "pause";
  };
  syncControls();
  $("field").onchange = (e) => { state.field = +e.target.value; colours = colourAll(); drawLegend(); draw(); };
  $("mode").onchange = (e) => { state.mode = +e.target.value; draw(); };
  $("amp").oninput = (e) => { state.amp = +e.target.value; syncControls(); draw(); };
  $("play").onclick = () => { state.paused = !state.paused; syncControls(); };
  $("svg").onclick = () => {
    const link = document.createElement("a");
    link.href = URL.createObjectURL(new Blob([svg()], { type: "image/svg+xml" }));
    link.download = (document.title || "rigidity").replace(/[^\w.-]+/g, "_") + ".svg";
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 1000);
  };
  if (box) { $("images").checked = state.images; $("images").onchange = (e) => { state.images = e.target.checked; instances = buildInstances(); draw(); }; }

  // ---- colours ----------------------------------------------------------------------------
  // A diverging scale: compression (f < 0) blue, zero grey, tension (f > 0) red; 41 steps,
  // each family against its own largest |value|.
  const STEPS = 41;
  // Values below this are zero (the report's unstressed tolerance: rounding, not stress).
  const FLOOR = (S.report && S.report.tolerances && S.report.tolerances.unstressed) || 1e-12;
  const palette = (function () {
    const lo = [33, 102, 172], mid = [200, 200, 200], hi = [178, 24, 43];
    const out = [];
    for (let k = 0; k < STEPS; k++) {
      const t = (k / (STEPS - 1)) * 2 - 1, a = Math.abs(t), end = t < 0 ? lo : hi;
      const c = mid.map((m, i) => Math.round(m + (end[i] - m) * a));
      out.push("rgb(" + c.join(",") + ")");
    }
    return out;
  })();
  function colourAll() {
    const f = fields[state.field];
    return families.map((fam) => {
      let vmax = 0;
      for (let k = 0; k < fam.count; k++) vmax = Math.max(vmax, Math.abs(f.v[fam.first + k]));
      if (vmax < FLOOR) vmax = 0;
      const bucket = new Uint8Array(fam.count);
      for (let k = 0; k < fam.count; k++) {
        const t = vmax > 0 ? (fam.tension_sign * f.v[fam.first + k]) / vmax : 0;
        bucket[k] = Math.round(((t + 1) / 2) * (STEPS - 1));
      }
      return { vmax, bucket };
    });
  }
  let colours = colourAll();
  function drawLegend() {
    const grad = "linear-gradient(to right," + palette.join(",") + ")";
    legend.innerHTML = "<div><b>" + esc(fields[state.field].name) + "</b>: compression blue, tension red</div>" +
      families.map((fam, k) => {
        const v = colours[k].vmax, sg = fam.tension_sign;
        const head = "<div>" + esc(fam.name) + " (" + fam.paint + "; " + esc(fam.meaning) + ")</div>";
        if (v === 0) return head + "<div>every |value| below " + fmt(FLOOR) + ": zero</div>";
        return head + '<div class="bar" style="background:' + grad + '"></div><div class="ends"><span>' + fmt(-sg * v) + "</span><span>0</span><span>" + fmt(sg * v) + "</span></div>";
      }).join("");
  }

  // ---- periodic images --------------------------------------------------------------------
  // Each element is drawn once per image of the box whose translate of it meets the box
  // (widened by MARGIN, in box fractions): a bar that crosses an edge shows on both sides.
  const MARGIN = 0.04;
  const frac = (x, y) => (box ? [(x - (box.gamma * y)) / box.lx, y / box.ly] : [0, 0]);
  function imageRange(lo1, hi1, lo2, hi2, out, e) {
    if (!box || !state.images) { out.push(e, 0, 0); return; }
    for (let iy = Math.ceil(-MARGIN - hi2); iy <= Math.floor(1 + MARGIN - lo2); iy++)
      for (let ix = Math.ceil(-MARGIN - hi1); ix <= Math.floor(1 + MARGIN - lo1); ix++)
        out.push(e, ix, iy);
  }
  function buildInstances() {
    const barI = [], polyI = [], diskI = [];
    if (dim === 2) {
      for (let b = 0; b < nBars; b++) {
        const i = bars[4 * b], j = bars[4 * b + 1];
        const a = frac(rest[2 * i], rest[2 * i + 1]);
        const c = frac(rest[2 * j] + shiftX(bars[4 * b + 2], bars[4 * b + 3]), rest[2 * j + 1] + shiftY(bars[4 * b + 2], bars[4 * b + 3]));
        imageRange(Math.min(a[0], c[0]), Math.max(a[0], c[0]), Math.min(a[1], c[1]), Math.max(a[1], c[1]), barI, b);
      }
      for (let p = 0; p < nPolys; p++) {
        let lo1 = Infinity, hi1 = -Infinity, lo2 = Infinity, hi2 = -Infinity;
        for (let k = offs[p]; k < offs[p + 1]; k++) {
          const v = corners[3 * k];
          const f = frac(rest[2 * v] + shiftX(corners[3 * k + 1], corners[3 * k + 2]), rest[2 * v + 1] + shiftY(corners[3 * k + 1], corners[3 * k + 2]));
          lo1 = Math.min(lo1, f[0]); hi1 = Math.max(hi1, f[0]); lo2 = Math.min(lo2, f[1]); hi2 = Math.max(hi2, f[1]);
        }
        imageRange(lo1, hi1, lo2, hi2, polyI, p);
      }
      if (radii) for (let d = 0; d < n; d++) {
        const f = frac(rest[2 * d], rest[2 * d + 1]);
        const r1 = radii[d] / (box ? Math.min(box.lx, box.ly) : 1);
        imageRange(f[0] - r1, f[0] + r1, f[1] - r1, f[1] + r1, diskI, d);
      }
    } else {
      for (let b = 0; b < nBars; b++) barI.push(b, 0, 0);
      for (let p = 0; p < nPolys; p++) polyI.push(p, 0, 0);
    }
    return { bars: Int32Array.from(barI), polys: Int32Array.from(polyI), disks: Int32Array.from(diskI) };
  }
  const T1 = performance.now();
  let instances = buildInstances();
  timings.instances = performance.now() - T1;

  // ---- projection -------------------------------------------------------------------------
  let W = 0, H = 0, dpr = 1, fit = { s: 1, cx: 0, cy: 0 };
  function resize() {
    dpr = window.devicePixelRatio || 1;
    W = canvas.clientWidth; H = canvas.clientHeight;
    canvas.width = Math.max(1, Math.round(W * dpr)); canvas.height = Math.max(1, Math.round(H * dpr));
    let lo, hi;
    if (box) { lo = [Math.min(0, box.gamma * box.ly), 0]; hi = [box.lx + Math.max(0, box.gamma * box.ly), box.ly]; }
    else {
      const e = extent(rest); lo = e[0]; hi = e[1];
      if (dim === 3) { const r = Math.max(...hi.map((h, c) => Math.abs(h - (hi[c] + lo[c]) / 2))) * 1.8; const c = hi.map((h, k) => (h + lo[k]) / 2); lo = [c[0] - r, c[1] - r]; hi = [c[0] + r, c[1] + r]; }
    }
    const pad = 0.06 * Math.max(hi[0] - lo[0], hi[1] - lo[1], 1e-12) + 0.5 * scaleLength * (box ? 0 : 1);
    const s = Math.min(W / (hi[0] - lo[0] + 2 * pad), H / (hi[1] - lo[1] + 2 * pad));
    fit = { s, cx: (lo[0] + hi[0]) / 2, cy: (lo[1] + hi[1]) / 2 };
  }
  const centre3 = dim === 3 ? (function () { const e = extent(rest); return [0, 1, 2].map((c) => (e[0][c] + e[1][c]) / 2); })() : null;
  // Screen coordinates of point p (with the image shift (sx, sy) in 2D) into out[0..2].
  function screen(p, sx, sy, out) {
    let x, y;
    if (dim === 3) {
      const r = state.rot, q = [X[3 * p] - centre3[0], X[3 * p + 1] - centre3[1], X[3 * p + 2] - centre3[2]];
      x = r[0] * q[0] + r[1] * q[1] + r[2] * q[2] + fit.cx;
      y = r[3] * q[0] + r[4] * q[1] + r[5] * q[2] + fit.cy;
    } else {
      x = X[2 * p] + shiftX(sx, sy); y = X[2 * p + 1] + shiftY(sx, sy);
    }
    const s = fit.s * state.zoom;
    out[0] = W / 2 + state.panX + (x - fit.cx) * s;
    out[1] = H / 2 + state.panY - (y - fit.cy) * s;
  }

  // ---- drawing ----------------------------------------------------------------------------
  const A = [0, 0], B = [0, 0];
  function polyPath(path, p, ix, iy) {
    for (let k = offs[p]; k < offs[p + 1]; k++) {
      screen(corners[3 * k], corners[3 * k + 1] + ix, corners[3 * k + 2] + iy, A);
      if (k === offs[p]) path.moveTo(A[0], A[1]); else path.lineTo(A[0], A[1]);
    }
    if (S.polygon_closed[p]) path.closePath();
  }
  ctx.newPath = () => new Path2D();
  function draw() {
    const t0 = performance.now();
    positions();
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, W, H);
    render(ctx, t0);
    const t1 = performance.now();
    view.frames++;
    view.lastFrameMs = t1 - t0;
    if (view.firstFrameMs === null) view.firstFrameMs = t1;
  }
  // Draw the frame at X on `g`: the canvas's context, or an SVG recorder with the same calls.
  function render(g, tp0) {
    const s = fit.s * state.zoom;
    const lw = Math.max(0.4, Math.min(3, 0.08 * scaleLength * s));
    // A software rasteriser (headless Chromium's) strokes lines up to 1 px wide as hairlines,
    // five times faster than wider ones, and round caps and joins cost more again: a large
    // picture is drawn in 1 px butt lines, a small one in thicker rounded ones.
    const many = instances.bars.length + instances.polys.length > 3 * 20000;
    g.lineJoin = many ? "miter" : "round"; g.lineCap = many ? "butt" : "round";
    if (box) {
      g.save();
      const c = [[0, 0], [1, 0], [1, 1], [0, 1]].map(([a, b]) => {
        const x = a * box.lx + b * box.gamma * box.ly, y = b * box.ly;
        return [W / 2 + state.panX + (x - fit.cx) * s, H / 2 + state.panY - (y - fit.cy) * s];
      });
      g.beginPath(); c.forEach((q, k) => (k ? g.lineTo(q[0], q[1]) : g.moveTo(q[0], q[1]))); g.closePath();
      g.strokeStyle = "#888"; g.setLineDash([4, 4]); g.lineWidth = 1; g.stroke(); g.setLineDash([]);
      if (state.images) {
        // Clip to the box widened by MARGIN.
        const m = MARGIN, w = [[-m, -m], [1 + m, -m], [1 + m, 1 + m], [-m, 1 + m]].map(([a, b]) => {
          const x = a * box.lx + b * box.gamma * box.ly, y = b * box.ly;
          return [W / 2 + state.panX + (x - fit.cx) * s, H / 2 + state.panY - (y - fit.cy) * s];
        });
        g.beginPath(); w.forEach((q, k) => (k ? g.lineTo(q[0], q[1]) : g.moveTo(q[0], q[1]))); g.closePath(); g.clip();
      }
    }
    // Disks.
    if (radii) {
      const I = instances.disks;
      g.lineWidth = 1;
      for (const rat of [false, true]) {
        g.beginPath();
        for (let k = 0; k < I.length; k += 3) {
          const d = I[k]; if (rattlers.has(d) !== rat) continue;
          screen(d, I[k + 1], I[k + 2], A);
          g.moveTo(A[0] + radii[d] * s, A[1]); g.arc(A[0], A[1], radii[d] * s, 0, 2 * Math.PI);
        }
        g.fillStyle = rat ? "#f4f4f4" : "#e3e9f0"; g.fill();
        g.strokeStyle = rat ? "#bbb" : "#7a8a9a"; g.setLineDash(rat ? [3, 3] : []); g.stroke();
      }
      g.setLineDash([]);
    }
    // The configuration at rest, faint under a displaced small picture: the mode's motion
    // reads in a still frame too.
    const displaced = state.mode >= 0 && Math.abs(Math.sin(state.phase)) > 1e-3;
    if (displaced && !many && !radii) {
      const moved = Float64Array.from(X);
      X.set(rest);
      const ghost = g.newPath();
      const I = instances.bars;
      for (let k = 0; k < I.length; k += 3) {
        const e = I[k];
        screen(bars[4 * e], I[k + 1], I[k + 2], A);
        screen(bars[4 * e + 1], bars[4 * e + 2] + I[k + 1], bars[4 * e + 3] + I[k + 2], B);
        ghost.moveTo(A[0], A[1]); ghost.lineTo(B[0], B[1]);
      }
      const P = instances.polys;
      for (let k = 0; k < P.length; k += 3) polyPath(ghost, P[k], P[k + 1], P[k + 2]);
      g.strokeStyle = "#e2e2e2"; g.lineWidth = 1.5 * lw + 0.5; g.stroke(ghost);
      X.set(moved);
    }
    // Families: fills first, then strokes, one path per colour.
    for (const pass of ["fill", "stroke"]) families.forEach((fam, f) => {
      if (fam.paint !== pass) return;
      const paths = palette.map(() => g.newPath());
      const bucket = colours[f].bucket;
      const I = fam.elements === "bars" ? instances.bars : instances.polys;
      for (let k = 0; k < I.length; k += 3) {
        const e = I[k], row = fam.rowOf[e]; if (row < 0) continue;
        const path = paths[bucket[row - fam.first]];
        if (fam.elements === "bars") {
          screen(bars[4 * e], I[k + 1], I[k + 2], A);
          screen(bars[4 * e + 1], bars[4 * e + 2] + I[k + 1], bars[4 * e + 3] + I[k + 2], B);
          path.moveTo(A[0], A[1]); path.lineTo(B[0], B[1]);
        } else polyPath(path, e, I[k + 1], I[k + 2]);
      }
      timings.paths = performance.now() - tp0;
      paths.forEach((p, c) => {
        if (pass === "fill") { g.fillStyle = palette[c]; g.fill(p); }
        else { g.strokeStyle = palette[c]; g.lineWidth = many ? 1 : fam.elements === "bars" ? 1.5 * lw + 0.5 : lw; g.stroke(p); }
      });
      if (pass === "fill") {
        const edge = g.newPath();
        for (let k = 0; k < I.length; k += 3) if (fam.rowOf[I[k]] >= 0) polyPath(edge, I[k], I[k + 1], I[k + 2]);
        g.strokeStyle = "rgba(60,60,60,0.35)"; g.lineWidth = 0.5; g.stroke(edge);
      }
    });
    // Points of frameworks and user models.
    if (!radii && S.kind !== "spring" && S.kind !== "vertex" && n <= 20000) {
      const r = Math.max(1.5, Math.min(5, 0.12 * scaleLength * s));
      g.beginPath();
      for (let p = 0; p < S.dots; p++) { if (pinned.has(p)) continue; screen(p, 0, 0, A); g.moveTo(A[0] + r, A[1]); g.arc(A[0], A[1], r, 0, 2 * Math.PI); }
      g.fillStyle = "#333"; g.fill();
      g.beginPath();
      for (const p of pinned) { screen(p, 0, 0, A); g.rect(A[0] - 1.4 * r, A[1] - 1.4 * r, 2.8 * r, 2.8 * r); }
      g.fillStyle = "#000"; g.fill();
    }
    if (box) g.restore();
  }

  // ---- SVG --------------------------------------------------------------------------------
  // The frame as a vector figure: the calls of `render` recorded as SVG paths (full circles
  // only, as `render` draws them; one clip, the box's).
  function svgRecorder() {
    const out = [], r = (x) => Math.round(x * 100) / 100;
    const path = () => ({
      d: [],
      moveTo(x, y) { this.d.push("M" + r(x) + " " + r(y)); },
      lineTo(x, y) { this.d.push("L" + r(x) + " " + r(y)); },
      closePath() { this.d.push("Z"); },
      arc(x, y, a) { this.d.push("M" + r(x - a) + " " + r(y) + "a" + r(a) + " " + r(a) + " 0 1 0 " + r(2 * a) + " 0a" + r(a) + " " + r(a) + " 0 1 0 " + r(-2 * a) + " 0"); },
      rect(x, y, w, h) { this.d.push("M" + r(x) + " " + r(y) + "h" + r(w) + "v" + r(h) + "h" + r(-w) + "Z"); },
    });
    let cur = path(), dash = [], groups = 0;
    const g = {
      fillStyle: "#000", strokeStyle: "#000", lineWidth: 1, lineCap: "butt", lineJoin: "miter",
      newPath: path,
      beginPath() { cur = path(); },
      moveTo(x, y) { cur.moveTo(x, y); }, lineTo(x, y) { cur.lineTo(x, y); },
      closePath() { cur.closePath(); }, arc(x, y, a) { cur.arc(x, y, a); },
      rect(x, y, w, h) { cur.rect(x, y, w, h); },
      setLineDash(d) { dash = d; },
      save() {}, restore() { while (groups > 0) { out.push("</g>"); groups--; } },
      clip() {
        out.push('<clipPath id="box"><path d="' + cur.d.join("") + '"/></clipPath><g clip-path="url(#box)">');
        groups++;
      },
      fill(p) { const q = p || cur; if (q.d.length) out.push('<path d="' + q.d.join("") + '" fill="' + this.fillStyle + '" stroke="none"/>'); },
      stroke(p) {
        const q = p || cur;
        if (!q.d.length) return;
        out.push('<path d="' + q.d.join("") + '" fill="none" stroke="' + this.strokeStyle + '" stroke-width="' + r(this.lineWidth) + '" stroke-linecap="' + this.lineCap + '" stroke-linejoin="' + this.lineJoin + '"' + (dash.length ? ' stroke-dasharray="' + dash.join(" ") + '"' : "") + "/>");
      },
    };
    g.finish = () => '<svg xmlns="http://www.w3.org/2000/svg" width="' + W + '" height="' + H + '" viewBox="0 0 ' + W + " " + H + '">' + '<rect width="100%" height="100%" fill="#fafafa"/>' + out.join("") + "</svg>\n";
    return g;
  }
  // The current frame as an SVG document.
  function svg() {
    positions();
    const g = svgRecorder();
    render(g, performance.now());
    return g.finish();
  }

  // ---- hover ------------------------------------------------------------------------------
  function segDist(px, py) {
    const dx = B[0] - A[0], dy = B[1] - A[1], l2 = dx * dx + dy * dy;
    const t = l2 > 0 ? Math.max(0, Math.min(1, ((px - A[0]) * dx + (py - A[1]) * dy) / l2)) : 0;
    return Math.hypot(px - A[0] - t * dx, py - A[1] - t * dy);
  }
  function inside(px, py, p, ix, iy) {
    let c = false;
    const m = offs[p + 1] - offs[p];
    for (let a = 0, b = m - 1; a < m; b = a++) {
      const ka = offs[p] + a, kb = offs[p] + b;
      screen(corners[3 * ka], corners[3 * ka + 1] + ix, corners[3 * ka + 2] + iy, A);
      screen(corners[3 * kb], corners[3 * kb + 1] + ix, corners[3 * kb + 2] + iy, B);
      if ((A[1] > py) !== (B[1] > py) && px < ((B[0] - A[0]) * (py - A[1])) / (B[1] - A[1]) + A[0]) c = !c;
    }
    return c;
  }
  function barLength(e) {
    let d2 = 0;
    for (let c = 0; c < dim; c++) {
      let d = X[dim * bars[4 * e + 1] + c] - X[dim * bars[4 * e] + c];
      if (c === 0) d += shiftX(bars[4 * e + 2], bars[4 * e + 3]);
      if (c === 1) d += shiftY(bars[4 * e + 2], bars[4 * e + 3]);
      d2 += d * d;
    }
    return Math.sqrt(d2);
  }
  function polyMeasures(p) {
    let area = 0, per = 0;
    const m = offs[p + 1] - offs[p], xs = [], ys = [];
    for (let k = offs[p]; k < offs[p + 1]; k++) {
      const v = corners[3 * k];
      xs.push(X[dim * v] + shiftX(corners[3 * k + 1], corners[3 * k + 2]));
      ys.push(X[dim * v + 1] + shiftY(corners[3 * k + 1], corners[3 * k + 2]));
    }
    for (let a = 0; a < m; a++) {
      const b = (a + 1) % m;
      if (S.polygon_closed[p] || b > 0) per += Math.hypot(xs[b] - xs[a], ys[b] - ys[a]);
      area += xs[a] * ys[b] - xs[b] * ys[a];
    }
    return { area: area / 2, per };
  }
  function describe(kind, e) {
    const f = fields[state.field];
    const lines = [];
    for (const fam of families) {
      if (fam.elements !== kind) continue;
      const row = fam.rowOf[e]; if (row < 0) continue;
      lines.push(fam.name + " row " + row + ": " + f.name + " = " + fmt(f.v[row]));
    }
    if (kind === "bars") {
      const L = barLength(e);
      lines.unshift("bar " + e + " (" + bars[4 * e] + "\u2013" + bars[4 * e + 1] + ")");
      if (radii) lines.push("distance " + fmt(L) + ", r_i + r_j " + fmt(radii[bars[4 * e]] + radii[bars[4 * e + 1]]));
      else lines.push("length " + fmt(L));
    } else {
      const q = polyMeasures(e);
      lines.unshift((S.kind === "vertex" ? "cell " : "polygon ") + e + " (" + (offs[e + 1] - offs[e]) + " corners)");
      lines.push((S.polygon_closed[e] ? "area " + fmt(q.area) + ", perimeter " : "length ") + fmt(q.per));
    }
    return lines.join("\n");
  }
  function hover(px, py) {
    let best = null, bd = 6;
    const I = instances.bars;
    for (let k = 0; k < I.length; k += 3) {
      const e = I[k];
      screen(bars[4 * e], I[k + 1], I[k + 2], A);
      screen(bars[4 * e + 1], bars[4 * e + 2] + I[k + 1], bars[4 * e + 3] + I[k + 2], B);
      if (Math.max(A[0], B[0]) < px - bd || Math.min(A[0], B[0]) > px + bd || Math.max(A[1], B[1]) < py - bd || Math.min(A[1], B[1]) > py + bd) continue;
      const d = segDist(px, py);
      if (d < bd) { bd = d; best = ["bars", e]; }
    }
    if (!best) {
      const P = instances.polys;
      for (let k = 0; k < P.length && !best; k += 3) if (S.polygon_closed[P[k]] && inside(px, py, P[k], P[k + 1], P[k + 2])) best = ["polygons", P[k]];
    }
    if (!best && radii) {
      const D = instances.disks;
      for (let k = 0; k < D.length && !best; k += 3) { screen(D[k], D[k + 1], D[k + 2], A); if (Math.hypot(px - A[0], py - A[1]) < radii[D[k]] * fit.s * state.zoom) best = ["disk", D[k]]; }
    }
    if (!best) return null;
    if (best[0] === "disk") return "disk " + best[1] + ": radius " + fmt(radii[best[1]]) + (rattlers.has(best[1]) ? " (rattler)" : "");
    return describe(best[0], best[1]);
  }

  // ---- interaction ------------------------------------------------------------------------
  let drag = null;
  canvas.addEventListener("pointerdown", (e) => { drag = { x: e.clientX, y: e.clientY }; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener("pointerup", () => (drag = null));
  canvas.addEventListener("pointermove", (e) => {
    const r = canvas.getBoundingClientRect(), px = e.clientX - r.left, py = e.clientY - r.top;
    if (drag) {
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y; drag = { x: e.clientX, y: e.clientY };
      if (dim === 3) rotate(dx * 0.01, dy * 0.01); else { state.panX += dx; state.panY += dy; }
      if (state.paused) draw();
      return;
    }
    const text = hover(px, py);
    tip.style.display = text ? "block" : "none";
    if (text) { tip.textContent = text; tip.style.left = px + 14 + "px"; tip.style.top = py + 14 + "px"; }
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const k = Math.exp(-e.deltaY * 0.0015), r = canvas.getBoundingClientRect();
    const px = e.clientX - r.left - W / 2, py = e.clientY - r.top - H / 2;
    state.panX = px - (px - state.panX) * k; state.panY = py - (py - state.panY) * k; state.zoom *= k;
    if (state.paused) draw();
  }, { passive: false });
  function rotate(yaw, pitch) {
    const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
    const Ry = [cy, 0, sy, 0, 1, 0, -sy, 0, cy], Rx = [1, 0, 0, 0, cp, -sp, 0, sp, cp];
    const mul = (a, b) => a.map((_, k) => { const i = Math.floor(k / 3), j = k % 3; return a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j]; });
    state.rot = mul(Rx, mul(Ry, state.rot));
  }
  if (dim === 3) rotate(0.5, -0.35);
  window.addEventListener("resize", () => { resize(); draw(); });

  // ---- the loop ---------------------------------------------------------------------------
  // One period of the mode every two seconds.
  const OMEGA = Math.PI;
  let last = null;
  function tick(now) {
    if (!state.paused && state.mode >= 0) {
      if (last !== null) state.phase += OMEGA * Math.min(0.1, (now - last) / 1000);
      draw();
    }
    last = now;
    requestAnimationFrame(tick);
  }
  // Where an element is drawn (CSS pixels in the canvas): a bar's midpoint, a polygon's first
  // corner's image centroid, a point.
  view.barMidpoint = (e) => { screen(bars[4 * e], 0, 0, A); screen(bars[4 * e + 1], bars[4 * e + 2], bars[4 * e + 3], B); return [(A[0] + B[0]) / 2, (A[1] + B[1]) / 2]; };
  view.polygonCentroid = (p) => { let x = 0, y = 0; const m = offs[p + 1] - offs[p]; for (let k = offs[p]; k < offs[p + 1]; k++) { screen(corners[3 * k], corners[3 * k + 1], corners[3 * k + 2], A); x += A[0] / m; y += A[1] / m; } return [x, y]; };
  view.modes = modes.map(modeLabel);
  view.fields = fields.map((f) => f.name);
  view.svg = svg;
  view.setPhase = (fraction) => { state.phase = fraction * 2 * Math.PI; draw(); };
  view.setMode = (k) => { state.mode = k; $("mode").value = k; draw(); };
  view.pause = () => { state.paused = true; syncControls(); };
  resize();
  drawLegend();
  draw();
  view.ready = true;
  document.body.dataset.ready = "1";
  requestAnimationFrame(tick);
})();
