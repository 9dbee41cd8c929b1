// The operator console page: live map and object list from server-sent events,
// verifications through POST /api/verification. Plain JavaScript, no build step.
(function () {
  "use strict";
  const params = new URLSearchParams(window.location.search);
  const token = params.get("token");
  if (token) {
    // The server set the token as a cookie; keep it out of the address bar and history.
    window.history.replaceState(null, "", window.location.pathname);
  }
  const headers = { "Content-Type": "application/json" };
  if (token) headers["X-Token"] = token;

  const canvas = document.getElementById("map");
  const ctx = canvas.getContext("2d");
  const listEl = document.getElementById("objects");
  const statusEl = document.getElementById("status");
  const resultEl = document.getElementById("result");
  const hereBtn = document.getElementById("here");
  const hintEl = document.getElementById("hint");

  const S = {
    state: null, paths: {}, coverage: [], mapImg: null, mapVersion: -1,
    selected: null, hereMode: false, view: null,
  };
  // For tests and benchmarks: when each object id was first drawn (ms since the epoch).
  window.vfStats = { seen: {}, firstState: null, events: 0 };
  // Map metres -> canvas pixels (CSS pixels from the canvas' top left), for tests.
  window.vfToClient = (x, y) => {
    const [px, py] = toPx(x, y);
    const rect = canvas.getBoundingClientRect();
    return [(px * rect.width) / canvas.width, (py * rect.height) / canvas.height];
  };

  // The canvas' colour [r, g, b, a] at a map point, for tests.
  window.vfPixel = (x, y) => {
    const [px, py] = toPx(x, y);
    return Array.from(ctx.getImageData(Math.round(px), Math.round(py), 1, 1).data);
  };

  function esc(s) {
    return String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;",
      '"': "&quot;", "'": "&#39;" }[c]));
  }
  function fmt(x, d) { return x === null || x === undefined ? "-" : Number(x).toFixed(d); }

  // ---------------------------------------------------------------- state
  function apply(snap) {
    for (const [frame, pts] of Object.entries(snap.paths)) {
      const have = S.paths[frame] || (S.paths[frame] = []);
      for (const p of pts) have.push(p);
    }
    for (const c of snap.coverage) S.coverage.push(c);
    S.state = snap;
    if (snap.map && snap.map.version !== S.mapVersion) {
      S.mapVersion = snap.map.version;
      const img = new Image();
      img.onload = () => { S.mapImg = img; draw(); };
      img.src = "/api/map.png?v=" + snap.map.version;
    }
    window.vfStats.events += 1;
    if (window.vfStats.firstState === null) window.vfStats.firstState = Date.now();
    renderStatus();
    renderList();
    draw();
    const now = Date.now();
    for (const o of snap.objects) {
      if (!(o.id in window.vfStats.seen)) window.vfStats.seen[o.id] = { page: now, server: o.appeared };
    }
  }

  function connect() {
    const es = new EventSource("/api/events");
    es.addEventListener("state", (ev) => {
      const snap = JSON.parse(ev.data);
      apply(snap);
    });
    es.onerror = () => {
      statusEl.innerHTML = '<span class="bad">connection lost; retrying&hellip;</span>';
      if (es.readyState === EventSource.CLOSED) {
        setTimeout(() => { S.paths = {}; S.coverage = []; connect(); }, 1000);
      }
    };
    es.onopen = () => { S.paths = {}; S.coverage = []; };
  }

  // ---------------------------------------------------------------- status
  function renderStatus() {
    const s = S.state, st = s.status;
    const parts = [];
    parts.push(s.running ? (s.source_done ? "stream ended, waiting for the operator" : "running")
      : (s.finished ? "run finished" : "starting"));
    parts.push("t = " + fmt(s.stamp, 1) + " s");
    if (st.progress) {
      const [done, total, unit] = st.progress;
      parts.push(total ? `${done}/${total} ${unit} (${Math.round((100 * done) / total)} %)`
        : `${done} ${unit}`);
    }
    parts.push(`${st.accepted} accepted`);
    parts.push(`${st.rate.toFixed(1)} msg/s`);
    parts.push(`${s.objects.length} objects, ${s.tracks.length} tracks`);
    let html = esc(parts.join(" · "));
    html += st.skipped ? ` · <span class="bad">${st.skipped} skipped</span>` : " · 0 skipped";
    if (st.last_error) html += ` · <span class="bad" title="${esc(st.last_error)}">last error: ${esc(st.last_error.slice(0, 80))}</span>`;
    statusEl.innerHTML = html;
    const det = Object.entries(st.detectors || {}).map(([name, d]) => {
      const rate = d.rate_hz === null ? "-" : d.rate_hz.toFixed(1);
      const bad = d.skipped ? ` <span class="bad">${d.skipped} skipped</span>` : "";
      return `${esc(name)} ${rate} Hz, last ${fmt(d.last_stamp, 1)} s${bad}`;
    });
    const detEl = document.getElementById("detectors");
    const nodes = s.nodes || [];
    if (nodes.length) { // on a bus: a line per node from nodes/<name>/status
      detEl.innerHTML = nodes.map((n) => {
        const cls = n.state === "alive" ? "ok" : "bad";
        const dropped = n.dropped ? `<span class="bad">${n.dropped} dropped</span>` : "0 dropped";
        const error = n.last_error ? ` · <span class="bad" title="${esc(n.last_error)}">last error: ${esc(n.last_error.slice(0, 60))}</span>` : "";
        return `<div class="node" data-node="${esc(n.name)}" data-state="${esc(n.state)}"><b>${esc(n.name)}</b> (${esc(n.kind)}): <span class="${cls}">${esc(n.state)}</span> · ${fmt(n.rate_hz, 1)} frames/s · in ${n.frames_in} · out ${n.frames_out} · ${dropped}${error}</div>`;
      }).join("");
    } else {
      detEl.innerHTML = det.join(" · ");
    }
  }

  // ---------------------------------------------------------------- list
  // Each object keeps its <li> and its buttons across updates: only the text
  // that changed is rewritten, so a click is never lost to a re-render.
  const items = new Map(); // object id -> {li, info, infoHtml, buttons}

  function infoHtml(o) {
    const scores = Object.entries(o.scores).sort((a, b) => b[1] - a[1]).slice(0, 5)
      .map(([k, v]) => `${esc(k)} ${v.toFixed(2)}`).join(" · ");
    const crops = o.crops.map((t) => `<img alt="evidence ${esc(t)}" title="${esc(t)}" src="/api/crop/${esc(t)}">`).join("");
    const p = o.position;
    return `<div class="ohead"><span><span class="oid">${esc(o.id)}</span> <span class="type">${esc(o.type)}</span></span>
      <span class="prob">P = ${o.probability.toFixed(3)}</span></div>
      <div class="scores">${scores}</div>
      <div class="meta">tracks: ${o.tracks.map(esc).join(", ")}</div>
      <div class="meta">at (${fmt(p[0], 2)}, ${fmt(p[1], 2)}, ${fmt(p[2], 2)}) m · r ${fmt(o.radius, 2)} m · seen ${fmt(o.first_seen, 1)}&ndash;${fmt(o.last_seen, 1)} s</div>
      ${crops ? `<div class="crops">${crops}</div>` : ""}
      ${o.undecidable.length ? `<div class="meta nodecide">${esc(o.type)}: not a victim claim (its ${o.undecidable.map(esc).join(", ")} tracks hold nothing else), nothing to confirm or reject; a victim at this place: <i>Victim here</i> on the map</div>` : ""}`;
  }

  function makeItem(id) {
    const li = document.createElement("li");
    li.dataset.objectId = id;
    const info = document.createElement("div");
    const buttons = document.createElement("div");
    buttons.className = "buttons";
    buttons.innerHTML = `<button type="button" class="confirm" data-act="confirm">Confirm victim</button>
      <button type="button" class="reject" data-act="reject">False victim</button>
      <button type="button" data-act="undo">Undo</button>`;
    li.append(info, buttons);
    return { li, info, infoHtml: "", buttons };
  }

  function renderList() {
    const objs = S.state.objects;
    document.getElementById("count").textContent = `(${objs.length})`;
    const ids = new Set(objs.map((o) => o.id));
    for (const [id, it] of items) if (!ids.has(id)) { it.li.remove(); items.delete(id); }
    objs.forEach((o, k) => {
      let it = items.get(o.id);
      if (!it) { it = makeItem(o.id); items.set(o.id, it); }
      const html = infoHtml(o);
      if (html !== it.infoHtml) { it.info.innerHTML = html; it.infoHtml = html; }
      it.li.dataset.type = o.type;
      it.li.className = (o.type === "victim" || o.type === "possible_victim" ? "urgent" : "") + (S.selected === o.id ? " selected" : "");
      it.li.style.borderLeftColor = o.color;
      const [confirm, reject, undo] = it.buttons.querySelectorAll("button");
      const fixed = o.undecidable.length > 0; // the server would refuse (fusion rules, 4.4)
      const op = S.state.operator; // the config's verification types (operator: section)
      confirm.disabled = fixed || o.type === op.confirm;
      reject.disabled = fixed || o.type === op.reject;
      undo.disabled = o.verifications.length === 0;
      if (listEl.children[k] !== it.li) listEl.insertBefore(it.li, listEl.children[k] || null);
    });
  }

  listEl.addEventListener("click", (ev) => {
    const btn = ev.target.closest("button");
    const li = ev.target.closest("li");
    if (!li) return;
    const id = li.dataset.objectId;
    if (!btn) { S.selected = id; renderList(); draw(); return; }
    const obj = S.state.objects.find((o) => o.id === id);
    if (!obj) return;
    const op = S.state.operator;
    if (btn.dataset.act === "confirm") send({ action: "add", type: op.confirm, object: id }, id);
    else if (btn.dataset.act === "reject") send({ action: "add", type: op.reject, object: id }, id);
    else if (btn.dataset.act === "undo") {
      for (const t of obj.verifications) send({ action: "delete", id: t }, id);
    }
  });

  async function send(verification, label) {
    resultEl.className = "result";
    resultEl.textContent = "sending…";
    let body;
    try {
      const r = await fetch("/api/verification", {
        method: "POST", headers, credentials: "same-origin", body: JSON.stringify({ verification }),
      });
      body = await r.json();
      if (!r.ok) throw new Error(body.error || r.statusText);
    } catch (e) {
      resultEl.className = "result err";
      resultEl.textContent = `${label}: rejected: ${e.message}`;
      return;
    }
    const now = body.objects.map((o) => `${o.id} is now ${o.type}`).join(", ");
    resultEl.className = "result ok";
    resultEl.textContent = verification.action === "delete"
      ? `${body.id} removed (undo of ${label})`
      : `${body.id} added${now ? ": " + now : ""}`;
  }

  // ---------------------------------------------------------------- map
  // The map image's corners in map coordinates: map_server's origin [x, y, yaw] is
  // the pose of the image's lower-left corner, the image turned by yaw about it.
  function mapCorners(m) {
    const [x0, y0] = m.origin, yaw = m.yaw || 0;
    const [w, h] = m.image_size && m.image_size[0] ? m.image_size
      : [m.width * m.resolution, m.height * m.resolution];
    const c = Math.cos(yaw), sn = Math.sin(yaw);
    return [[0, 0], [w, 0], [w, h], [0, h]].map(([u, v]) => [x0 + c * u - sn * v, y0 + sn * u + c * v]);
  }
  window.vfMapCorners = () => (S.state && S.state.map ? mapCorners(S.state.map) : null);

  function bounds() {
    const s = S.state;
    if (s.map) {
      const cs = mapCorners(s.map);
      const xs = cs.map((p) => p[0]), ys = cs.map((p) => p[1]);
      return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
    }
    let b = [Infinity, Infinity, -Infinity, -Infinity];
    const add = (x, y) => { b = [Math.min(b[0], x), Math.min(b[1], y), Math.max(b[2], x), Math.max(b[3], y)]; };
    for (const pts of Object.values(S.paths)) for (const p of pts) add(p[0], p[1]);
    for (const o of s.objects) add(o.position[0], o.position[1]);
    for (const t of s.tracks) add(t.position[0], t.position[1]);
    const c = s.cover_cell;
    for (const [i, j] of S.coverage) { add(i * c, j * c); add((i + 1) * c, (j + 1) * c); }
    if (!isFinite(b[0])) b = [-5, -5, 5, 5];
    return [b[0] - 1, b[1] - 1, b[2] + 1, b[3] + 1];
  }

  function fitCanvas() {
    const w = canvas.clientWidth || 900;
    const [x0, y0, x1, y1] = bounds();
    const h = Math.max(200, Math.min(window.innerHeight - 160, (w * (y1 - y0)) / Math.max(x1 - x0, 1e-6)));
    if (canvas.width !== Math.round(w) || canvas.height !== Math.round(h)) {
      canvas.width = Math.round(w); canvas.height = Math.round(h);
    }
    const scale = Math.min(canvas.width / (x1 - x0), canvas.height / (y1 - y0));
    const ox = (canvas.width - scale * (x1 - x0)) / 2, oy = (canvas.height - scale * (y1 - y0)) / 2;
    S.view = { x0, y0, x1, y1, scale, ox, oy };
  }
  function toPx(x, y) {
    const v = S.view;
    return [v.ox + (x - v.x0) * v.scale, canvas.height - v.oy - (y - v.y0) * v.scale];
  }
  function toWorld(px, py) {
    const v = S.view;
    return [v.x0 + (px - v.ox) / v.scale, v.y0 + (canvas.height - v.oy - py) / v.scale];
  }

  function draw() {
    if (!S.state) return;
    fitCanvas();
    const s = S.state, v = S.view;
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    // canvas y grows downwards: a map turned by yaw (counter-clockwise) turns by -yaw here
    function inMapFrame(fn) {
      const [x0, y0] = s.map.origin;
      const [w, h] = s.map.image_size && s.map.image_size[0] ? s.map.image_size
        : [s.map.width * s.map.resolution, s.map.height * s.map.resolution];
      const [ox, oy] = toPx(x0, y0);
      ctx.save(); ctx.translate(ox, oy); ctx.rotate(-(s.map.yaw || 0));
      fn(w * v.scale, h * v.scale);
      ctx.restore();
    }
    if (S.mapImg && s.map) {
      ctx.imageSmoothingEnabled = false;
      inMapFrame((w, h) => ctx.drawImage(S.mapImg, 0, -h, w, h));
    }
    if (document.getElementById("show-cover").checked) {
      const c = s.cover_cell;
      ctx.save();
      if (s.map) { // the covered area is clipped to the (turned) map
        ctx.beginPath();
        mapCorners(s.map).forEach(([x, y], k) => { const [px, py] = toPx(x, y); if (k) ctx.lineTo(px, py); else ctx.moveTo(px, py); });
        ctx.closePath();
        ctx.clip();
      }
      ctx.fillStyle = "rgba(40, 140, 255, 0.16)";
      for (const [i, j] of S.coverage) {
        const [px, py] = toPx(i * c, (j + 1) * c);
        ctx.fillRect(px, py, c * v.scale + 0.5, c * v.scale + 0.5);
      }
      ctx.restore();
    }
    ctx.lineWidth = 2; ctx.strokeStyle = "#1f5fbf";
    for (const pts of Object.values(S.paths)) {
      ctx.beginPath();
      pts.forEach((p, k) => { const [px, py] = toPx(p[0], p[1]); if (k) ctx.lineTo(px, py); else ctx.moveTo(px, py); });
      ctx.stroke();
    }
    for (const [, pose] of Object.entries(s.poses)) {
      const [x, y, , yaw] = pose;
      const [px, py] = toPx(x, y);
      ctx.save(); ctx.translate(px, py); ctx.rotate(-yaw);
      ctx.beginPath(); ctx.moveTo(12, 0); ctx.lineTo(-7, 7); ctx.lineTo(-7, -7); ctx.closePath();
      ctx.fillStyle = "#1f5fbf"; ctx.fill(); ctx.restore();
    }
    if (document.getElementById("show-tracks").checked) {
      ctx.lineWidth = 1.2;
      for (const t of s.tracks) {
        const [px, py] = toPx(t.position[0], t.position[1]);
        ctx.beginPath(); ctx.arc(px, py, Math.max(3, t.radius * v.scale), 0, 2 * Math.PI);
        ctx.strokeStyle = t.color; ctx.stroke();
      }
    }
    ctx.font = "12px system-ui, sans-serif";
    for (const o of s.objects) {
      const [px, py] = toPx(o.position[0], o.position[1]);
      const r = Math.max(6, o.radius * v.scale);
      ctx.beginPath(); ctx.arc(px, py, r, 0, 2 * Math.PI);
      ctx.fillStyle = o.color + "99"; ctx.fill();
      ctx.lineWidth = S.selected === o.id ? 3.5 : 1.8;
      ctx.strokeStyle = S.selected === o.id ? "#0b7" : o.color; ctx.stroke();
      ctx.fillStyle = "#111";
      ctx.fillText(`${o.id.replace("object/", "#")} ${o.type}`, px + r + 3, py - 3);
    }
    renderLegend();
  }

  function renderLegend() {
    const seen = new Map();
    for (const o of S.state.objects) seen.set(o.type, o.base_color);
    const el = document.getElementById("legend");
    const html = "Objects: " + [...seen].map(([t, c]) => `<i style="background:${c}"></i>${esc(t)}`).join("") +
      " &nbsp;· colour darkened by probability (eq. 5.1/5.2) · blue: robot path and pose · light blue: covered area";
    if (el.innerHTML !== html) el.innerHTML = html;
  }

  canvas.addEventListener("click", (ev) => {
    if (!S.view) return;
    const rect = canvas.getBoundingClientRect();
    const px = ((ev.clientX - rect.left) * canvas.width) / rect.width;
    const py = ((ev.clientY - rect.top) * canvas.height) / rect.height;
    const [x, y] = toWorld(px, py);
    if (S.hereMode) {
      setHere(false);
      send({ action: "add", type: S.state.operator.confirm, position: [x, y] }, `victim here (${x.toFixed(2)}, ${y.toFixed(2)})`);
      return;
    }
    let best = null, bestD = 15;
    for (const o of S.state.objects) {
      const [ox, oy] = toPx(o.position[0], o.position[1]);
      const d = Math.hypot(ox - px, oy - py);
      if (d < bestD) { best = o; bestD = d; }
    }
    if (best) {
      S.selected = best.id; renderList(); draw();
      const li = listEl.querySelector(`li[data-object-id="${best.id}"]`);
      if (li) li.scrollIntoView({ block: "nearest" });
    }
  });

  function setHere(on) {
    S.hereMode = on;
    hereBtn.classList.toggle("active", on);
    canvas.classList.toggle("here", on);
    hintEl.textContent = on ? "click the map where the victim is" : "";
  }
  hereBtn.addEventListener("click", () => setHere(!S.hereMode));
  for (const id of ["show-tracks", "show-cover"]) document.getElementById(id).addEventListener("change", draw);
  window.addEventListener("resize", draw);

  document.getElementById("export").addEventListener("click", async () => {
    const el = document.getElementById("exported");
    el.textContent = "exporting…";
    try {
      const r = await fetch("/api/export", { method: "POST", headers, credentials: "same-origin", body: "{}" });
      const body = await r.json();
      if (!r.ok) throw new Error(body.error || r.statusText);
      el.innerHTML = "Exported to " + esc(body.folder) + ": " + Object.entries(body.files)
        .map(([n, u]) => `<a href="${esc(u)}" download>${esc(n)}</a>`).join("");
    } catch (e) {
      el.textContent = "export failed: " + e.message;
    }
  });

  connect();
})();
