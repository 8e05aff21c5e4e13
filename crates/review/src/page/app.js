// walkertrack review: the page. Plain JavaScript, no build step; the
// server (crates/review) embeds this file. State lives in `S`; every
// change of frame, correction or run redraws the three canvases.
'use strict';

const S = {
  run: null,          // /api/run's `run`: one array per quantity
  corr: new Map(),    // position -> {u, v} or {absent: true}
  canUndo: false,
  k: 0,               // the cursor's frame position
  image: null,        // the cursor's frame, decoded
  imageK: -1,
  zoom: null,         // {scale, ox, oy}: canvas px = o + (pixel + 0.5) * scale
  mosaic: null,       // {meta, image}
  pendingSince: 0,
  lastFrameMs: null,
  sinceRerun: 0,
  errors: [],
};

const $ = (id) => document.getElementById(id);
const COLOURS = {
  d: '#2e7dd7', q: '#f29900', m: '#d93025', c: '#1e8e3e', a: '#9334e6',
};
const NAMES = { d: 'detected', q: 'doubtful', m: 'missing', c: 'corrected', a: 'absent' };
const TRAIL = 15;

window.addEventListener('error', (e) => S.errors.push(String(e.message)));
window.addEventListener('unhandledrejection', (e) => S.errors.push(String(e.reason)));
{
  const original = console.error.bind(console);
  console.error = (...args) => { S.errors.push(args.map(String).join(' ')); original(...args); };
}

function status(text) { $('status').textContent = text; }

async function api(method, path, body) {
  // Every change is sent as JSON: the server refuses changes that are not.
  const options = { method, headers: {} };
  if (method !== 'GET') options.headers['Content-Type'] = 'application/json';
  if (body !== undefined) options.body = JSON.stringify(body);
  const response = await fetch(path, options);
  const text = await response.text();
  let value = null;
  try { value = text ? JSON.parse(text) : null; } catch (_) { value = { error: text }; }
  if (!response.ok) {
    throw new Error((value && value.error) || `${method} ${path}: ${response.status}`);
  }
  return value;
}

function setCorrections(c) {
  S.corr = new Map();
  for (const item of c.list) {
    S.corr.set(item.position, item.absent ? { absent: true } : { u: item.u, v: item.v });
  }
  S.canUndo = c.can_undo;
  $('undo').disabled = !S.canUndo;
  const list = $('corrections');
  list.textContent = '';
  const title = document.createElement('div');
  title.textContent = `${c.list.length} corrections, saved in ${c.file}`;
  list.appendChild(title);
  for (const item of c.list) {
    const a = document.createElement('a');
    a.textContent = item.absent ? `${item.frame}: absent` : `${item.frame}: ${item.u.toFixed(1)}, ${item.v.toFixed(1)}`;
    a.onclick = () => go(item.position);
    list.appendChild(a);
  }
}

// The flag shown for a frame: a correction made since the last re-run wins.
function flagOf(k) {
  const c = S.corr.get(k);
  if (c) return c.absent ? 'a' : 'c';
  return S.run.flag[k];
}

function pixelOf(k) {
  const c = S.corr.get(k);
  if (c) return c.absent ? null : { u: c.u, v: c.v };
  const u = S.run.u[k];
  return u === null ? null : { u, v: S.run.v[k] };
}

// The walker of frame j on the ground, in the camera trajectory's frame.
function groundOf(j) {
  const c = S.corr.get(j);
  if (c && !c.absent) return pixelToGround(j, c.u, c.v);
  if (c && c.absent) return null;
  const x = S.run.wx[j];
  return x === null ? null : { x, y: S.run.wy[j] };
}

function pixelToGround(k, u, v) {
  const r = S.run;
  const lx = (u - r.cu) * r.m_per_px, ly = -(v - r.cv) * r.m_per_px;
  const c = Math.cos(r.ctheta[k]), s = Math.sin(r.ctheta[k]);
  return { x: r.cx[k] + c * lx - s * ly, y: r.cy[k] + s * lx + c * ly };
}

function groundToPixel(k, g) {
  const r = S.run;
  const dx = g.x - r.cx[k], dy = g.y - r.cy[k];
  const c = Math.cos(r.ctheta[k]), s = Math.sin(r.ctheta[k]);
  const lx = c * dx + s * dy, ly = -s * dx + c * dy;
  return { u: r.cu + lx / r.m_per_px, v: r.cv - ly / r.m_per_px };
}

// ---- the frame --------------------------------------------------------

function fit() {
  const canvas = $('frame');
  const scale = Math.min(canvas.width / S.run.width_px, canvas.height / S.run.height_px);
  S.zoom = { scale, ox: (canvas.width - scale * S.run.width_px) / 2, oy: (canvas.height - scale * S.run.height_px) / 2 };
}

function loadFrame(k) {
  const image = new Image();
  const started = performance.now();
  image.onload = () => {
    if (k !== S.k) return;
    S.image = image;
    S.imageK = k;
    S.lastFrameMs = performance.now() - started;
    drawFrame();
    info();
  };
  image.onerror = () => { if (k === S.k) status(`frame ${k} could not be read`); };
  image.src = `/api/frame/${k}`;
}

// The canvas's pixels follow its size on the screen, so a zoomed frame is
// drawn sharp; the zoom scales with it. A pixel or two of layout rounding
// is not a new size.
function sizeCanvas(canvas) {
  const r = canvas.getBoundingClientRect();
  const w = Math.round(r.width), h = Math.round(r.height);
  if (w > 0 && h > 0 && (Math.abs(canvas.width - w) > 2 || Math.abs(canvas.height - h) > 2)) {
    const ratio = w / canvas.width;
    canvas.width = w;
    canvas.height = h;
    return ratio;
  }
  return 0;
}

function drawFrame() {
  const canvas = $('frame');
  const ratio = S.run ? sizeCanvas(canvas) : 0;
  if (ratio && S.zoom) { S.zoom.scale *= ratio; S.zoom.ox *= ratio; S.zoom.oy *= ratio; }
  const g = canvas.getContext('2d');
  g.setTransform(1, 0, 0, 1, 0, 0);
  g.fillStyle = '#111';
  g.fillRect(0, 0, canvas.width, canvas.height);
  if (!S.run || !S.zoom) return;
  const z = S.zoom;
  if (S.image && S.imageK === S.k) {
    g.imageSmoothingEnabled = z.scale < 2;
    g.drawImage(S.image, z.ox, z.oy, S.run.width_px * z.scale, S.run.height_px * z.scale);
  }
  const at = (p) => ({ x: z.ox + (p.u + 0.5) * z.scale, y: z.oy + (p.v + 0.5) * z.scale });
  // The trail: the walker's neighbouring positions seen from this frame.
  g.lineWidth = 1.5;
  g.strokeStyle = 'rgba(128,203,196,0.9)';
  g.beginPath();
  let open = false;
  for (let j = Math.max(0, S.k - TRAIL); j <= Math.min(S.run.frames - 1, S.k + TRAIL); j++) {
    const w = groundOf(j);
    if (!w) { open = false; continue; }
    const p = at(groundToPixel(S.k, w));
    if (open) g.lineTo(p.x, p.y); else g.moveTo(p.x, p.y);
    open = true;
  }
  g.stroke();
  for (let j = Math.max(0, S.k - TRAIL); j <= Math.min(S.run.frames - 1, S.k + TRAIL); j++) {
    const w = groundOf(j);
    if (!w || j === S.k) continue;
    const p = at(groundToPixel(S.k, w));
    g.fillStyle = j < S.k ? 'rgba(128,203,196,0.9)' : 'rgba(255,255,255,0.7)';
    g.fillRect(p.x - 1.5, p.y - 1.5, 3, 3);
  }
  const flag = flagOf(S.k);
  const here = pixelOf(S.k);
  if (here) {
    const p = at(here);
    const radius = Math.max(8, 0.6 * (S.run.summary.walker_length_px || 16) * z.scale);
    g.strokeStyle = COLOURS[flag];
    g.lineWidth = 2;
    g.beginPath();
    g.arc(p.x, p.y, radius, 0, 2 * Math.PI);
    g.moveTo(p.x - radius - 6, p.y); g.lineTo(p.x - radius + 4, p.y);
    g.moveTo(p.x + radius - 4, p.y); g.lineTo(p.x + radius + 6, p.y);
    g.stroke();
    g.font = '13px system-ui, sans-serif';
    g.fillStyle = COLOURS[flag];
    const conf = S.corr.has(S.k) ? '' : ` ${S.run.confidence[S.k].toFixed(2)}`;
    g.fillText(`${NAMES[flag]}${conf}`, p.x + radius + 8, p.y - 6);
  } else {
    g.font = '15px system-ui, sans-serif';
    g.fillStyle = COLOURS[flag];
    g.fillText(NAMES[flag], 12, 24);
  }
}

// Canvas coordinates of a mouse event (the canvas is scaled by CSS).
function canvasPoint(canvas, e) {
  const r = canvas.getBoundingClientRect();
  return { x: (e.clientX - r.left) * canvas.width / r.width, y: (e.clientY - r.top) * canvas.height / r.height };
}

function setupFrameMouse() {
  const canvas = $('frame');
  let drag = null;
  canvas.addEventListener('mousedown', (e) => {
    drag = { start: canvasPoint(canvas, e), moved: false, ox: S.zoom.ox, oy: S.zoom.oy };
  });
  canvas.addEventListener('mousemove', (e) => {
    if (!drag) return;
    const p = canvasPoint(canvas, e);
    const dx = p.x - drag.start.x, dy = p.y - drag.start.y;
    if (Math.abs(dx) + Math.abs(dy) > 4) drag.moved = true;
    if (drag.moved) { S.zoom.ox = drag.ox + dx; S.zoom.oy = drag.oy + dy; drawFrame(); }
  });
  window.addEventListener('mouseup', (e) => {
    if (!drag) return;
    const moved = drag.moved;
    drag = null;
    if (moved || e.target !== canvas) return;
    const p = canvasPoint(canvas, e);
    const u = (p.x - S.zoom.ox) / S.zoom.scale - 0.5;
    const v = (p.y - S.zoom.oy) / S.zoom.scale - 0.5;
    if (u < -0.5 || v < -0.5 || u > S.run.width_px - 0.5 || v > S.run.height_px - 0.5) return;
    correct({ position: S.k, u: Math.round(u * 100) / 100, v: Math.round(v * 100) / 100 });
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    zoomAt(canvasPoint(canvas, e), e.deltaY < 0 ? 1.25 : 0.8);
  }, { passive: false });
}

function zoomAt(p, factor) {
  const z = S.zoom;
  const scale = Math.min(64, Math.max(0.25, z.scale * factor));
  z.ox = p.x - (p.x - z.ox) * scale / z.scale;
  z.oy = p.y - (p.y - z.oy) * scale / z.scale;
  z.scale = scale;
  drawFrame();
}

// ---- the timeline -----------------------------------------------------

function drawTimeline() {
  const canvas = $('timeline');
  const width = Math.max(300, Math.round(canvas.getBoundingClientRect().width)) || 1200;
  if (canvas.width !== width) canvas.width = width;
  const g = canvas.getContext('2d');
  const W = canvas.width, H = canvas.height, n = S.run.frames;
  const top = 14;
  g.clearRect(0, 0, W, H);
  // Per column: the lowest confidence and the most telling mark.
  const rank = { d: 0, c: 1, a: 2, q: 3, m: 4 };
  const lowest = new Float32Array(W).fill(2);
  const mark = new Array(W).fill('d');
  for (let k = 0; k < n; k++) {
    const x = Math.min(W - 1, Math.floor(k * W / n));
    const f = flagOf(k);
    const c = f === 'c' ? 1 : (f === 'm' || f === 'a') ? 0 : S.run.confidence[k];
    if (c < lowest[x]) lowest[x] = c;
    if (rank[f] > rank[mark[x]]) mark[x] = f;
  }
  for (let x = 0; x < W; x++) {
    if (lowest[x] > 1.5) continue;
    const h = Math.max(1, lowest[x] * (H - top - 2));
    g.fillStyle = '#9bb7d9';
    g.fillRect(x, H - h, 1, h);
    if (mark[x] !== 'd') {
      g.fillStyle = COLOURS[mark[x]];
      g.fillRect(x, 2, 1, top - 4);
    }
  }
  const cx = (S.k + 0.5) * W / n;
  g.fillStyle = '#000';
  g.fillRect(Math.round(cx) - 1, 0, 2, H);
}

function setupTimeline() {
  const canvas = $('timeline');
  let down = false;
  const jump = (e) => {
    const p = canvasPoint(canvas, e);
    go(Math.floor(p.x / canvas.width * S.run.frames));
  };
  canvas.addEventListener('mousedown', (e) => { down = true; jump(e); });
  canvas.addEventListener('mousemove', (e) => { if (down) jump(e); });
  window.addEventListener('mouseup', () => { down = false; });
}

// ---- the ground -------------------------------------------------------

function groundTransform() {
  const r = S.run;
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  const grow = (x, y) => { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); };
  if (S.mosaic) {
    const m = S.mosaic.meta;
    grow(m.x_min_m, m.y_max_m);
    grow(m.x_min_m + m.width_px * m.m_per_px, m.y_max_m - m.height_px * m.m_per_px);
  } else {
    for (let k = 0; k < r.frames; k++) {
      grow(r.cx[k], r.cy[k]);
      if (r.wx[k] !== null) grow(r.wx[k], r.wy[k]);
    }
  }
  const canvas = $('ground');
  const pad = 8;
  const span = Math.max(x1 - x0, y1 - y0, 1e-3);
  const s = (Math.min(canvas.width, canvas.height) - 2 * pad) / span;
  const ox = pad + (canvas.width - 2 * pad - s * (x1 - x0)) / 2;
  const oy = pad + (canvas.height - 2 * pad - s * (y1 - y0)) / 2;
  return { s, x0, y1, ox, oy,
    to: (x, y) => ({ x: ox + (x - x0) * s, y: oy + (y1 - y) * s }),
    from: (px, py) => ({ x: x0 + (px - ox) / s, y: y1 - (py - oy) / s }) };
}

function drawGround() {
  const canvas = $('ground');
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  const r = S.run;
  const t = groundTransform();
  if (S.mosaic) {
    const m = S.mosaic.meta;
    const a = t.to(m.x_min_m, m.y_max_m);
    g.drawImage(S.mosaic.image, a.x, a.y, m.width_px * m.m_per_px * t.s, m.height_px * m.m_per_px * t.s);
  }
  const path = (xs, ys, colour, width) => {
    g.strokeStyle = colour;
    g.lineWidth = width;
    g.beginPath();
    let open = false;
    const step = Math.max(1, Math.floor(r.frames / 6000));
    for (let k = 0; k < r.frames; k += step) {
      if (xs[k] === null) continue;
      const p = t.to(xs[k], ys[k]);
      if (open) g.lineTo(p.x, p.y); else g.moveTo(p.x, p.y);
      open = true;
    }
    g.stroke();
  };
  path(r.cx, r.cy, 'rgba(30,90,200,0.7)', 1);
  path(r.wx, r.wy, 'rgba(220,30,30,0.9)', 1.2);
  // The cursor: the camera's view and the walker.
  const corners = [[-0.5, -0.5], [r.width_px - 0.5, -0.5], [r.width_px - 0.5, r.height_px - 0.5], [-0.5, r.height_px - 0.5]];
  g.strokeStyle = '#000';
  g.lineWidth = 1.5;
  g.beginPath();
  corners.forEach(([u, v], i) => {
    const w = pixelToGround(S.k, u, v);
    const p = t.to(w.x, w.y);
    if (i === 0) g.moveTo(p.x, p.y); else g.lineTo(p.x, p.y);
  });
  g.closePath();
  g.stroke();
  const w = groundOf(S.k);
  if (w) {
    const p = t.to(w.x, w.y);
    g.fillStyle = COLOURS[flagOf(S.k)];
    g.beginPath();
    g.arc(p.x, p.y, 4, 0, 2 * Math.PI);
    g.fill();
  }
}

function setupGround() {
  const canvas = $('ground');
  canvas.addEventListener('click', (e) => {
    const t = groundTransform();
    const p = canvasPoint(canvas, e);
    const q = t.from(p.x, p.y);
    // The frame whose camera was nearest the point.
    let best = 0, bestD = Infinity;
    for (let k = 0; k < S.run.frames; k++) {
      const d = (S.run.cx[k] - q.x) ** 2 + (S.run.cy[k] - q.y) ** 2;
      if (d < bestD) { bestD = d; best = k; }
    }
    go(best);
  });
}

// ---- navigation and edits ---------------------------------------------

function info() {
  const r = S.run;
  const f = flagOf(S.k);
  const frameMs = S.lastFrameMs === null ? '' : ` · frame in ${S.lastFrameMs.toFixed(0)} ms`;
  const why = !S.corr.has(S.k) && r.reason[S.k] ? ` (${r.reason[S.k]})` : '';
  $('where').textContent = `frame ${r.frame[S.k]} (${S.k + 1} of ${r.frames}) · t = ${r.t[S.k].toFixed(2)} s · ${NAMES[f]}${why}` +
    (S.corr.has(S.k) ? '' : ` · confidence ${r.confidence[S.k].toFixed(2)}`) + frameMs;
  const s = r.summary;
  $('info').textContent = `${s.frames} frames: ${s.doubtful_frames} doubtful, ${s.missing_frames} missing, ` +
    `${S.corr.size} corrections (${S.sinceRerun} since the last re-run); walker ${Number(s.walker_path_m).toFixed(3)} m, ` +
    `camera ${Number(s.camera_path_m).toFixed(3)} m (${r.camera})`;
}

function go(k) {
  if (!S.run) return;
  k = Math.max(0, Math.min(S.run.frames - 1, k));
  S.k = k;
  document.body.dataset.frame = String(k);
  loadFrame(k);
  drawFrame();
  drawTimeline();
  drawGround();
  info();
}

function nextDoubtful(direction) {
  for (let k = S.k + direction; k >= 0 && k < S.run.frames; k += direction) {
    const f = flagOf(k);
    if (f === 'q' || f === 'm') { go(k); return; }
  }
  status(direction > 0 ? 'no doubtful frame after this one' : 'no doubtful frame before this one');
}

async function correct(body) {
  try {
    setCorrections(await api('POST', '/api/correction', body));
    S.sinceRerun += 1;
    status(body.absent ? `frame ${S.run.frame[body.position]}: absent, saved` : `frame ${S.run.frame[body.position]} corrected, saved`);
    redraw();
    // Few clicks for an hour of footage: straight on to the next frame to look at.
    if ($('advance').checked && body.position === S.k) nextDoubtful(1);
  } catch (e) { status(e.message); }
}

async function clearCorrection() {
  if (!S.corr.has(S.k)) return;
  try {
    setCorrections(await api('DELETE', `/api/correction/${S.k}`));
    S.sinceRerun += 1;
    status('correction removed, saved');
    redraw();
  } catch (e) { status(e.message); }
}

async function undo() {
  try {
    const r = await api('POST', '/api/undo');
    setCorrections(r.corrections);
    if (r.undone !== null) { S.sinceRerun += 1; go(r.undone); status('undone, saved'); } else status('nothing to undo');
    redraw();
  } catch (e) { status(e.message); }
}

async function rerun() {
  $('rerun').disabled = true;
  status('re-running the reconstruction with the corrections…');
  try {
    const r = await api('POST', '/api/rerun');
    await loadRun();
    S.sinceRerun = 0;
    status(`re-run in ${r.seconds.toFixed(1)} s${r.camera_pass_computed ? ' (camera trajectory computed first)' : ''}: ` +
      `${r.doubtful_frames} doubtful, ${r.missing_frames} missing`);
    document.body.dataset.reruns = String(Number(document.body.dataset.reruns || 0) + 1);
  } catch (e) { status(e.message); }
  $('rerun').disabled = false;
}

function redraw() { drawFrame(); drawTimeline(); drawGround(); info(); }

function setupKeys() {
  window.addEventListener('keydown', (e) => {
    if (!S.run || (e.target.tagName === 'INPUT' && e.target.type === 'text')) return;
    const step = e.ctrlKey ? 100 : e.shiftKey ? 10 : 1;
    const key = e.key;
    if ((e.ctrlKey || e.metaKey) && (key === 'z' || key === 'Z')) { e.preventDefault(); undo(); return; }
    if (key === 'ArrowRight' || key === 'd' || key === 'D') go(S.k + step);
    else if (key === 'ArrowLeft' || key === 'a' || key === 'A') go(S.k - step);
    else if (key === 'n') nextDoubtful(1);
    else if (key === 'N' || key === 'p' || key === 'P') nextDoubtful(-1);
    else if (key === 'x' || key === 'X') correct({ position: S.k, absent: true });
    else if (key === 'Delete' || key === 'Backspace') clearCorrection();
    else if (key === 'u' || key === 'U') undo();
    else if (key === 'r' || key === 'R') rerun();
    else if (key === '+' || key === '=') zoomAt({ x: $('frame').width / 2, y: $('frame').height / 2 }, 1.25);
    else if (key === '-') zoomAt({ x: $('frame').width / 2, y: $('frame').height / 2 }, 0.8);
    else if (key === '0') { fit(); drawFrame(); }
    else if (key === 'Home') go(0);
    else if (key === 'End') go(S.run.frames - 1);
    else return;
    e.preventDefault();
  });
  $('prev').onclick = () => go(S.k - 1);
  $('next').onclick = () => go(S.k + 1);
  $('prev-doubtful').onclick = () => nextDoubtful(-1);
  $('next-doubtful').onclick = () => nextDoubtful(1);
  $('absent').onclick = () => correct({ position: S.k, absent: true });
  $('clear').onclick = () => clearCorrection();
  $('undo').onclick = () => undo();
  $('rerun').onclick = () => rerun();
}

async function loadRun() {
  const r = await api('GET', '/api/run');
  S.run = r.run;
  setCorrections(r.corrections);
  document.title = `walkertrack review: ${r.dir}`;
  if (!S.zoom) fit();
  go(Math.min(S.k, S.run.frames - 1));
}

async function loadMosaic() {
  try {
    const meta = await api('GET', '/api/mosaic');
    const image = new Image();
    image.onload = () => { S.mosaic = { meta, image }; drawGround(); };
    image.src = '/api/mosaic.png';
  } catch (e) { status(`no mosaic: ${e.message}`); }
}

// For the browser test (`?selftest`): clicks as a person would (the same
// mouse events on the same canvases) and writes what happened into the page.
async function selftest() {
  const out = {};
  const wait = (ms) => new Promise((ok) => setTimeout(ok, ms));
  const mouse = (target, type, x, y) => {
    const r = target.getBoundingClientRect();
    target.dispatchEvent(new MouseEvent(type, {
      bubbles: true, clientX: r.left + x * r.width / target.width, clientY: r.top + y * r.height / target.height,
    }));
  };
  const frame = $('frame'), timeline = $('timeline');
  // Jump to the middle of the run through the timeline.
  mouse(timeline, 'mousedown', timeline.width * 0.5, 30);
  mouse(timeline, 'mouseup', timeline.width * 0.5, 30);
  out.timeline_position = S.k;
  out.frames = S.run.frames;
  for (let i = 0; i < 100 && S.imageK !== S.k; i++) await wait(20);
  out.frame_loaded = S.imageK === S.k;
  out.frame_ms = S.lastFrameMs;
  // Click at pixel (100, 120) of that frame.
  const x = S.zoom.ox + (100 + 0.5) * S.zoom.scale, y = S.zoom.oy + (120 + 0.5) * S.zoom.scale;
  mouse(frame, 'mousedown', x, y);
  mouse(frame, 'mouseup', x, y);
  for (let i = 0; i < 100 && !S.corr.has(S.k); i++) await wait(20);
  out.corrected = S.corr.get(S.k) || null;
  // A key: the next frame, marked absent.
  window.dispatchEvent(new KeyboardEvent('keydown', { key: 'ArrowRight' }));
  window.dispatchEvent(new KeyboardEvent('keydown', { key: 'x' }));
  for (let i = 0; i < 100 && !S.corr.has(S.k); i++) await wait(20);
  out.absent_position = S.k;
  out.absent = S.corr.get(S.k) || null;
  out.errors = S.errors;
  const pre = $('selftest');
  pre.textContent = JSON.stringify(out);
  pre.hidden = false;
  document.body.dataset.selftest = 'done';
}

async function main() {
  setupFrameMouse();
  setupTimeline();
  setupGround();
  setupKeys();
  window.addEventListener('resize', () => { if (S.run) { drawFrame(); drawTimeline(); } });
  try {
    const query = new URLSearchParams(location.search);
    // `?frame=N` opens at frame position N (a link to a frame to look at).
    if (query.has('frame')) S.k = Math.max(0, parseInt(query.get('frame'), 10) || 0);
    await loadRun();
    status('ready');
    // `?zoom=F` zooms on the walker of that frame.
    const factor = parseFloat(query.get('zoom'));
    const here = pixelOf(S.k);
    if (factor > 0 && here) {
      zoomAt({ x: S.zoom.ox + (here.u + 0.5) * S.zoom.scale, y: S.zoom.oy + (here.v + 0.5) * S.zoom.scale }, factor);
    }
    if (query.has('selftest')) await selftest();
    else loadMosaic();
  } catch (e) {
    status(`cannot load the run: ${e.message}`);
    S.errors.push(e.message);
  }
}

main();
