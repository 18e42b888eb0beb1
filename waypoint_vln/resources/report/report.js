// The evaluation report's pages (index, episode, compare), vanilla JavaScript, no network.
// Data come from <script> files the Python side writes (data/run.js, data/episodes/<n>.js,
// data/compare.js), because browsers do not let a page opened from disk fetch local JSON.
"use strict";

(function () {
  const SVG = "http://www.w3.org/2000/svg";

  function el(tag, attrs, ...children) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined) continue;
      if (k === "text") node.textContent = v;
      else if (k === "class") node.className = v;
      else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
      else node.setAttribute(k, v);
    }
    for (const child of children) if (child !== null && child !== undefined) node.append(child);
    return node;
  }

  function svg(tag, attrs, ...children) {
    const node = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs || {})) if (v !== null && v !== undefined) node.setAttribute(k, v);
    for (const child of children) node.append(child);
    return node;
  }

  function fmt(value, kind) {
    if (value === null || value === undefined) return "-";
    switch (kind) {
      case "fraction": return (100 * value).toFixed(1);
      case "m": case "s": return value.toFixed(2);
      case "flag": return value ? "yes" : "no";
      case "count": return String(Math.round(value));
      case "scene": return sceneName(value);
      default: return String(value);
    }
  }

  const UNITS = { fraction: "%", m: "m", s: "s" };

  // shading of an attention weight among `count`: uniform weight 1/count -> 1/3, 3/count or more -> 1
  function opacity(weight, count) {
    return Math.min(1, (weight * count) / 3).toFixed(3);
  }

  // "procgen/house_1/house_1.glb" -> "house_1" (the table shows the short name, its title the id)
  function sceneName(id) {
    return String(id).split("/").pop().replace(/\.[^.]+$/, "");
  }

  function simpleTable(header, rows, textColumns) {
    const textCols = new Set(textColumns || [0]);
    return el("table", {},
      el("thead", {}, el("tr", {}, ...header.map((h, i) => el("th", { class: textCols.has(i) ? "text" : null, text: h })))),
      el("tbody", {}, ...rows.map(r => el("tr", {}, ...r.map((c, i) => el("td", { class: textCols.has(i) ? "text" : null, text: c }))))));
  }

  function plotGrid(container, plots, prefix) {
    if (!plots.length) container.append(el("p", { class: "note", text: "No plot has data for this run." }));
    for (const p of plots) {
      container.append(el("figure", {},
        el("img", { src: prefix + p.file, alt: p.title }),
        el("figcaption", {}, el("b", { text: p.title + ". " }), p.caption)));
    }
  }

  // ------------------------------------------------------------------ sortable, filterable table

  function compareValues(a, b) {
    const an = a === null || a === undefined, bn = b === null || b === undefined;
    if (an || bn) return an && bn ? 0 : (an ? 1 : -1);   // missing values last
    if (typeof a === "number" && typeof b === "number") return a - b;
    const fa = Number(a), fb = Number(b);
    if (!Number.isNaN(fa) && !Number.isNaN(fb) && String(a).trim() !== "" && String(b).trim() !== "") return fa - fb;
    return String(a).localeCompare(String(b));
  }

  // columns: [{key, title, kind}]; options: {pageSize, rowLink(row) -> href, outcome(row) -> true/false/null,
  // searchKey, sceneKey, hashState}
  function dataTable(container, columns, rows, options) {
    const state = { sort: null, dir: "asc", outcome: "all", scene: "", q: "", page: 0 };
    const pageSize = options.pageSize || 50;
    if (options.hashState) Object.assign(state, readHash());

    const count = el("span", { class: "count" });
    const search = el("input", { type: "search", placeholder: "search the instruction", value: state.q, "aria-label": "search" });
    const outcome = el("select", { "aria-label": "outcome" },
      ...[["all", "all episodes"], ["success", "successes"], ["failure", "failures"]].map(([v, t]) => el("option", { value: v, text: t })));
    outcome.value = state.outcome;
    const scenes = options.sceneKey ? [...new Set(rows.map(r => r[options.sceneKey]))].sort() : [];
    const scene = el("select", { "aria-label": "scene" }, el("option", { value: "", text: "all scenes" }),
      ...scenes.map(s => el("option", { value: s, text: sceneName(s) })));
    scene.value = state.scene;
    const controls = el("div", { class: "controls" });
    if (options.searchKey) controls.append(search);
    if (options.outcome) controls.append(outcome);
    if (options.sceneKey && scenes.length > 1) controls.append(scene);
    controls.append(count);

    const headRow = el("tr", {});
    for (const c of columns) {
      const th = el("th", { class: "sortable" + (["text", "scene", "links"].includes(c.kind) ? " text" : ""), "data-key": c.key,
        title: c.unit ? `${c.title} (${c.unit})` : c.title, text: c.unit ? `${c.title} (${c.unit})` : c.title });
      th.addEventListener("click", () => {
        state.dir = state.sort === c.key && state.dir === "asc" ? "desc" : "asc";
        state.sort = c.key; state.page = 0; render();
      });
      headRow.append(th);
    }
    const tbody = el("tbody", {});
    const table = el("table", { class: "episodes" }, el("thead", {}, headRow), tbody);
    const prev = el("button", { type: "button", text: "previous", class: "prev-page" });
    const next = el("button", { type: "button", text: "next", class: "next-page" });
    const pageInfo = el("span", { class: "page-info" });
    prev.addEventListener("click", () => { state.page -= 1; render(); });
    next.addEventListener("click", () => { state.page += 1; render(); });
    const pager = el("div", { class: "pager" }, prev, pageInfo, next);
    container.append(controls, table, pager);

    search.addEventListener("input", () => { state.q = search.value; state.page = 0; render(); });
    outcome.addEventListener("change", () => { state.outcome = outcome.value; state.page = 0; render(); });
    scene.addEventListener("change", () => { state.scene = scene.value; state.page = 0; render(); });

    function visible() {
      const q = state.q.trim().toLowerCase();
      let out = rows.filter(r =>
        (!q || String(r[options.searchKey] || "").toLowerCase().includes(q)) &&
        (state.outcome === "all" || !options.outcome || options.outcome(r) === (state.outcome === "success")) &&
        (!state.scene || r[options.sceneKey] === state.scene));
      if (state.sort) {
        const sign = state.dir === "asc" ? 1 : -1;
        out = out.map((r, i) => [r, i]).sort((x, y) => {
          const c = compareValues(x[0][state.sort], y[0][state.sort]);
          const missing = x[0][state.sort] === null || x[0][state.sort] === undefined || y[0][state.sort] === null || y[0][state.sort] === undefined;
          return (missing ? c : sign * c) || x[1] - y[1];
        }).map(p => p[0]);
      }
      return out;
    }

    function cell(row, c) {
      const value = row[c.key];
      if (c.kind === "links") {
        const td = el("td", { class: "text" });
        for (const [label, href] of value || []) td.append(el("a", { href, text: label }), " ");
        return td;
      }
      const cls = c.kind === "text" || c.kind === "scene" ? (c.key === options.searchKey ? "text instruction" : "text")
        : c.kind === "flag" && value !== null && value !== undefined ? (value ? "yes" : "no") : null;
      return el("td", { class: cls, title: c.kind === "text" || c.kind === "scene" ? String(value) : null, text: fmt(value, c.kind) });
    }

    function render() {
      const shown = visible();
      const pages = Math.max(1, Math.ceil(shown.length / pageSize));
      state.page = Math.min(Math.max(0, state.page), pages - 1);
      const slice = shown.slice(state.page * pageSize, (state.page + 1) * pageSize);
      tbody.replaceChildren(...slice.map(r => {
        const tr = el("tr", { "data-n": r.n !== undefined ? String(r.n) : null, "data-id": r.id, class: options.rowLink ? "clickable" : null },
          ...columns.map(c => cell(r, c)));
        if (options.rowLink) tr.addEventListener("click", ev => { if (ev.target.tagName !== "A") location.href = options.rowLink(r); });
        return tr;
      }));
      for (const th of headRow.children) {
        th.classList.toggle("sorted-asc", th.dataset.key === state.sort && state.dir === "asc");
        th.classList.toggle("sorted-desc", th.dataset.key === state.sort && state.dir === "desc");
      }
      count.textContent = `${shown.length} of ${rows.length} episodes`;
      pageInfo.textContent = `page ${state.page + 1} of ${pages}`;
      prev.disabled = state.page === 0;
      next.disabled = state.page >= pages - 1;
      if (options.hashState) writeHash();
    }

    function readHash() {
      const p = new URLSearchParams(location.hash.slice(1));
      const s = {};
      for (const k of ["sort", "dir", "outcome", "scene", "q"]) if (p.has(k)) s[k] = p.get(k);
      if (p.has("page")) s.page = parseInt(p.get("page"), 10) - 1 || 0;
      return s;
    }

    function writeHash() {
      const p = new URLSearchParams();
      if (state.sort) { p.set("sort", state.sort); p.set("dir", state.dir); }
      if (state.outcome !== "all") p.set("outcome", state.outcome);
      if (state.scene) p.set("scene", state.scene);
      if (state.q) p.set("q", state.q);
      if (state.page) p.set("page", String(state.page + 1));
      history.replaceState(null, "", p.toString() ? "#" + p.toString() : location.pathname);
    }

    render();
    return { render, state };
  }

  // ------------------------------------------------------------------ index page

  function initIndex() {
    const run = window.REPORT_RUN;
    document.title = run.title;
    document.getElementById("title").textContent = run.title;
    document.getElementById("subtitle").textContent = run.subtitle;
    document.getElementById("summary-table").append(simpleTable(["metric", "unit", "value"], run.summary));
    document.getElementById("summary-note").textContent = run.summary_note;
    plotGrid(document.getElementById("plot-grid"), run.plots, "");
    const columns = run.columns.map(([key, title, kind]) => ({ key, title, kind, unit: UNITS[kind] }));
    dataTable(document.getElementById("episode-table"), columns, run.episodes, {
      pageSize: run.page_size, searchKey: "instruction", sceneKey: "scene", hashState: true,
      outcome: r => (r.success === null ? null : r.success === 1), rowLink: r => "episode.html#" + r.n,
    });
  }

  // ------------------------------------------------------------------ episode page

  function initEpisode() {
    const run = window.REPORT_RUN;
    let script = null;
    window.reportEpisode = data => renderEpisode(run, data);
    function load() {
      const n = parseInt(location.hash.slice(1), 10);
      const index = Number.isInteger(n) && n >= 0 && n < run.episodes.length ? n : 0;
      if (script) script.remove();
      script = el("script", { src: `data/episodes/${index}.js` });
      script.addEventListener("error", () => {
        document.getElementById("title").replaceChildren(el("span", { class: "error", text: `episode data data/episodes/${index}.js is missing` }));
      });
      document.head.append(script);
    }
    window.addEventListener("hashchange", load);
    // left / right arrow keys: previous / next episode
    document.addEventListener("keydown", ev => {
      if (ev.target.tagName === "INPUT" || ev.altKey || ev.ctrlKey || ev.metaKey) return;
      const link = document.querySelector(ev.key === "ArrowLeft" ? "#episode-nav a.prev" : ev.key === "ArrowRight" ? "#episode-nav a.next" : null);
      if (link) link.click();
    });
    load();
  }

  function renderEpisode(run, d) {
    const rows = run.episodes;
    document.title = `episode ${d.id} - ${run.title}`;
    const badge = d.success === null ? el("span", { class: "badge other", text: d.stopped ? "stopped" : "not stopped" })
      : el("span", { class: "badge " + (d.success ? "success" : "failure"), text: d.success ? "success" : "failure" });
    document.getElementById("title").replaceChildren(`Episode ${d.id}`, badge);
    document.getElementById("subtitle").textContent = `scene ${d.scene} · ${run.title} · episode ${d.n + 1} of ${rows.length}`;
    const nav = document.getElementById("episode-nav");
    const link = (n, text, cls) => (n === null || n === undefined ? el("span", { class: cls, text }) : el("a", { href: "#" + n, class: cls, text }));
    let nextFailure = null;
    for (let k = 1; k < rows.length; k++) { const r = rows[(d.n + k) % rows.length]; if (r.success === 0) { nextFailure = r.n; break; } }
    nav.replaceChildren(el("a", { href: "index.html", text: "all episodes" }),
      link(d.n > 0 ? d.n - 1 : null, "\u2190 previous", "prev"), link(d.n + 1 < rows.length ? d.n + 1 : null, "next \u2192", "next"),
      link(nextFailure, "next failure", "next-failure"));

    // instruction, words shaded by the attention of the selected waypoint (when recorded)
    const words = d.tokens || d.instruction.split(/\s+/);
    const instruction = document.getElementById("instruction");
    const spans = words.map(w => el("span", { class: "word", text: w }));
    instruction.replaceChildren(...spans.flatMap((s, i) => (i ? [" ", s] : [s])));
    document.getElementById("attention-note").textContent = d.has_attention
      ? "Words are shaded by the instruction attention of the waypoint under the pointer, the bar under each strip by its pano attention " +
        "over the 12 frames: opacity = weight x count / 3 (uniform attention gives a light shade, 3x the uniform weight or more full colour). " +
        "Recorded by replaying the episode with the run's model."
      : "";
    function shade(weights) {
      spans.forEach((s, i) => { s.style.background = weights && i < weights.length ? `rgba(255, 127, 14, ${opacity(weights[i], weights.length)})` : ""; });
    }

    document.getElementById("metrics").replaceChildren(simpleTable(["metric", "unit", "value"], d.metrics));
    renderMaps(run, d);
    renderWaypoints(run, d, shade);
  }

  function renderMaps(run, d) {
    const box = document.getElementById("maps");
    box.replaceChildren();
    const multi = d.levels.length > 1;
    d.levels.forEach((level, li) => {
      const on = i => !multi || d.position_levels[i] === li;
      const [x0, z0, w, h] = level.extent;
      const whole = `${x0} ${z0} ${w} ${h}`;
      const pts = d.positions.filter((_, i) => on(i));
      const focus = pts.concat(d.reference, d.goal ? [[d.goal[0] - d.radius, d.goal[1] - d.radius], [d.goal[0] + d.radius, d.goal[1] + d.radius]] : []);
      if (multi && !pts.length) return;
      const xs = focus.map(p => p[0]), zs = focus.map(p => p[1]);
      const pad = 1.5;
      let fx0 = Math.min(...xs) - pad, fz0 = Math.min(...zs) - pad, fw = Math.max(...xs) - fx0 + pad, fh = Math.max(...zs) - fz0 + pad;
      const side = Math.max(fw, fh);
      fx0 -= (side - fw) / 2; fz0 -= (side - fh) / 2;
      const zoomed = `${fx0.toFixed(2)} ${fz0.toFixed(2)} ${side.toFixed(2)} ${side.toFixed(2)}`;
      const line = (points, attrs) => svg("polyline", Object.assign({ points: points.map(p => p.join(",")).join(" "), fill: "none", "vector-effect": "non-scaling-stroke" }, attrs));
      const square = (p, color, label) => svg("rect", { x: p[0] - 0.22, y: p[1] - 0.22, width: 0.44, height: 0.44, fill: color, stroke: "#000", "stroke-width": 0.04, class: label },
        svg("title", {}, document.createTextNode(label)));
      const map = svg("svg", { viewBox: zoomed, preserveAspectRatio: "xMidYMid meet", role: "img", "aria-label": `map of episode ${d.id}` },
        svg("image", { href: "maps/" + level.image, x: x0, y: z0, width: w, height: h, preserveAspectRatio: "none" }));
      // agent path segments on this floor
      let segment = [];
      const segments = [];
      d.positions.forEach((p, i) => { if (on(i)) segment.push(p); else if (segment.length) { segments.push(segment); segment = []; } });
      if (segment.length) segments.push(segment);
      if (!multi || d.reference_level === li) map.append(line(d.reference, { stroke: "#1f5fbf", "stroke-width": 2.5, "stroke-dasharray": "7 5", class: "reference" }));
      for (const s of segments) map.append(line(s, { stroke: "#ff7f0e", "stroke-width": 2.5, class: "agent-path" }));
      if (d.goal && (!multi || d.goal_level === li)) {
        map.append(svg("circle", { cx: d.goal[0], cy: d.goal[1], r: d.radius, fill: "rgba(214,39,40,0.06)", stroke: "#d62728", "stroke-dasharray": "6 4", "stroke-width": 1.5, "vector-effect": "non-scaling-stroke", class: "success-radius" }));
        map.append(square(d.goal, "#d62728", "goal"));
      }
      if (on(0)) map.append(square(d.positions[0], "#1f3fff", "start"));
      d.waypoints.forEach(wp => {
        if (multi && wp.level !== li) return;
        const g = svg("g", { class: "waypoint-mark", "data-k": wp.k },
          svg("circle", { cx: wp.target[0], cy: wp.target[1], r: 0.25, fill: "#fff", stroke: "#000", "stroke-width": 1.2, "vector-effect": "non-scaling-stroke" }),
          svg("text", { x: wp.target[0], y: wp.target[1] + 0.11, "font-size": 0.3, "text-anchor": "middle", "font-family": "sans-serif" }, document.createTextNode(String(wp.k))),
          svg("title", {}, document.createTextNode(`waypoint ${wp.k}: r ${wp.r} m, theta ${wp.theta_deg} deg`)));
        g.addEventListener("click", () => { const card = document.getElementById("wp-" + wp.k); if (card) card.scrollIntoView({ behavior: "smooth", block: "center" }); });
        map.append(g);
      });
      let showingWhole = false;
      const toggle = el("button", { type: "button", text: "whole floor" });
      toggle.addEventListener("click", () => {
        showingWhole = !showingWhole;
        map.setAttribute("viewBox", showingWhole ? whole : zoomed);
        toggle.textContent = showingWhole ? "zoom to the episode" : "whole floor";
      });
      box.append(el("figure", { class: "map-figure" }, map, toggle,
        el("figcaption", { text: multi ? `floor ${level.level} (floor at y = ${level.floor_y} m)` : "" })));
    });
    document.getElementById("map-note").textContent =
      `Reference path dashed blue, agent path orange, waypoint targets numbered (click one for its frames), start blue, goal red with the ${d.radius} m success radius. ` +
      "Rooms by type, objects in their colour, doors white, cells that are not walkable shaded; x to the right, -z up, metres.";
  }

  function renderWaypoints(run, d, shade) {
    const box = document.getElementById("waypoints");
    box.replaceChildren();
    const order = run.panorama_order;
    const labels = order.map(f => { const a = ((f * 30 + 180) % 360) - 180; return `f${f} ${a > 0 ? "+" : ""}${a === -180 ? 180 : a}\u00b0`; });
    const note = [];
    if (d.waypoints.length) {
      note.push("Each strip: the 12 frames seen at the waypoint's decision pose (RGB above depth; white = " + run.depth_max + " m or farther), " +
        "rendered from the scene at report time; the frame behind at the left edge, ahead in the middle, angles counter-clockwise (left) positive. " +
        "The orange box marks the chosen frame; theta = frame x 30\u00b0 + offset.");
      if (!d.frames_rendered) note.push(d.frames_reason);
    } else {
      note.push("This agent acts with low-level actions (no waypoints); its motion commands:");
    }
    document.getElementById("waypoint-note").textContent = note.join(" ");
    const cmdText = cs => cs.map(c => c.kind === "rotate" ? `rotate ${c.amount > 0 ? "+" : ""}${c.amount.toFixed(1)}\u00b0 (${c.seconds.toFixed(2)} s)`
      : `translate ${c.amount.toFixed(2)} m (${c.seconds.toFixed(2)} s)`).join(" \u00b7 ");
    for (const wp of d.waypoints) {
      const head = `Waypoint ${wp.k}: r ${wp.r.toFixed(2)} m, theta ${wp.theta_deg > 0 ? "+" : ""}${wp.theta_deg.toFixed(1)}\u00b0 ` +
        `(frame ${wp.frame}, offset ${wp.offset_deg > 0 ? "+" : ""}${wp.offset_deg.toFixed(1)}\u00b0)` + (wp.seconds !== null ? ` \u2014 ${wp.seconds.toFixed(2)} s` : "");
      const card = el("div", { class: "waypoint", id: "wp-" + wp.k }, el("h3", { text: head }));
      if (wp.frames) {
        const col = order.indexOf(wp.frame);
        const strip = el("div", { class: "strip" },
          el("img", { src: wp.frames, alt: `frames at waypoint ${wp.k}`, width: run.frame_display * 12, height: run.frame_display * 2 }),
          el("div", { class: "chosen", style: `left: ${(100 * col / 12).toFixed(4)}%; width: ${(100 / 12).toFixed(4)}%` }));
        card.append(strip, el("div", { class: "strip-labels", style: `width: ${run.frame_display * 12}px` }, ...labels.map(t => el("span", { text: t }))));
        if (wp.pano_attention) {
          card.append(el("div", { class: "pano-attention", title: "pano attention over the 12 frames", style: `width: ${run.frame_display * 12}px` },
            ...order.map(f => el("span", { title: `frame ${f}: ${wp.pano_attention[f].toFixed(3)}`,
              style: `background: rgba(31, 95, 191, ${opacity(wp.pano_attention[f], 12)})` }))));
        }
      }
      if (wp.commands) card.append(el("div", { class: "commands", text: "commands: " + (cmdText(wp.commands) || "none") }));
      card.addEventListener("mouseenter", () => {
        shade(wp.instruction_attention || null);
        for (const m of document.querySelectorAll(".waypoint-mark")) m.classList.toggle("active", m.dataset.k === String(wp.k));
        card.classList.add("active");
      });
      card.addEventListener("mouseleave", () => { card.classList.remove("active"); });
      box.append(card);
    }
    const first = box.querySelector(".waypoint");
    if (first && d.has_attention) first.dispatchEvent(new Event("mouseenter"));   // show step 1's attention at first
    if (d.commands) box.append(el("div", { class: "waypoint" }, el("div", { class: "commands", text: cmdText(d.commands) })));
    const stop = d.stopped ? "The agent called STOP." : "The agent did not call STOP (step limit).";
    box.append(el("p", { class: "note", text: `${stop} EET ${fmt(d.eet, "s")} s over ${d.num_commands} motion commands.` }));
  }

  // ------------------------------------------------------------------ comparison page

  function initCompare() {
    const c = window.REPORT_COMPARE;
    document.title = c.title;
    document.getElementById("title").textContent = c.title;
    document.getElementById("subtitle").textContent = c.subtitle;
    const names = c.runs.map(r => r.report ? el("a", { href: r.report, text: r.name }) : r.name);
    const table = simpleTable(c.table.header, c.table.rows);
    table.querySelectorAll("tbody tr").forEach((tr, i) => { tr.firstChild.replaceChildren(names[i]); });
    document.getElementById("compare-table").append(table);
    document.getElementById("summary-note").textContent = c.table.note;
    plotGrid(document.getElementById("plot-grid"), c.plots, "");
    document.getElementById("diff-note").textContent = c.diff.note;
    const columns = c.diff.columns.map(([key, title, kind]) => ({ key, title, kind, unit: UNITS[kind] }));
    dataTable(document.getElementById("diff-table"), columns, c.diff.rows, { pageSize: 50, searchKey: "instruction", sceneKey: "scene", hashState: true });
  }

  document.addEventListener("DOMContentLoaded", () => {
    const page = document.body.dataset.page;
    if (page === "index") initIndex();
    else if (page === "episode") initEpisode();
    else if (page === "compare") initCompare();
  });
})();
