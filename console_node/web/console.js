// The operator's console (docs/console.md): the live map, alarms, camera
// grid and nodes, fed by the console node's event stream (/api/events) and
// its camera pictures (/api/cameras/ID/frame.jpg). Plain JavaScript, no
// library. window.panoptes holds figures the browser tests read.
'use strict';

const P = window.panoptes = {
  site: null,
  targets: null,
  alarms: {alarms: [], active: 0, unacknowledged: 0},
  health: null,
  events: {targets: 0, alarms: 0, health: 0},
  // Per targets event: ms from capture (step time) to drawn, and from the
  // console sending it to drawn (both on this host's wall clock).
  latency: {capture: [], console: []},
  pictures: {},     // camera -> pictures shown
  pictureFirst: {}, // camera -> time of the first picture (ms)
  selected: null,   // alarm id shown in the detail panel
  big: null,        // camera shown large
};
const viewer = Math.random().toString(36).slice(2, 10);
const $ = (id) => document.getElementById(id);
const num = (v) => (v === undefined || v === null ? 0 : Number(v));
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('data-')) e.setAttribute(k, v);
    else e[k] = v;
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

function clock(ns) {
  if (!num(ns)) return '-';
  return new Date(num(ns) / 1e6).toLocaleTimeString([], {hour12: false});
}

function keep(list, v, n = 600) {
  list.push(v);
  if (list.length > n) list.shift();
}

// ------------------------------------------------------------------ the map

const TARGET_COLOURS = ['#5fb3ff', '#ff9f43', '#7bed9f', '#ff6b9a', '#70e0e0', '#c49bff', '#ffd86b', '#9aa8ff'];
const colourOf = (id) => TARGET_COLOURS[num(id) % TARGET_COLOURS.length];

class MapView {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  fit() {
    const s = P.site;
    const dpr = window.devicePixelRatio || 1;
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (this.canvas.width !== Math.round(w * dpr) || this.canvas.height !== Math.round(h * dpr)) {
      this.canvas.width = Math.round(w * dpr);
      this.canvas.height = Math.round(h * dpr);
    }
    // The area with a margin, and the cameras if they stand outside it.
    let x0 = s.min_x, y0 = s.min_y, x1 = s.max_x, y1 = s.max_y;
    for (const c of s.cameras) {
      if (!c.position) continue;
      x0 = Math.min(x0, c.position.x); y0 = Math.min(y0, c.position.y);
      x1 = Math.max(x1, c.position.x); y1 = Math.max(y1, c.position.y);
    }
    x0 -= 1; y0 -= 1; x1 += 1; y1 += 1;
    const scale = Math.min(w / (x1 - x0), h / (y1 - y0));
    const ox = (w - (x1 - x0) * scale) / 2, oy = (h - (y1 - y0) * scale) / 2;
    this.dpr = dpr;
    this.scale = scale;
    this.px = (x, y) => [ox + (x - x0) * scale, oy + (y1 - y) * scale];
    this.bounds = {x0, y0, x1, y1};
  }

  poly(points, close) {
    const c = this.ctx;
    c.beginPath();
    points.forEach((p, i) => {
      const [x, y] = this.px(p.x || 0, p.y || 0);
      if (i === 0) c.moveTo(x, y); else c.lineTo(x, y);
    });
    if (close) c.closePath();
  }

  draw() {
    if (!P.site) return;
    this.fit();
    const c = this.ctx, s = P.site;
    c.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    c.clearRect(0, 0, this.canvas.clientWidth, this.canvas.clientHeight);
    const active = P.alarms.alarms.filter((a) => a.active);
    const healthOf = {};
    for (const cam of (P.health ? P.health.cameras : [])) healthOf[cam.id] = cam.health;

    // Grid, 1 m (5 m stronger).
    c.lineWidth = 1;
    const b = this.bounds;
    for (let x = Math.ceil(b.x0); x <= b.x1; x++) {
      c.strokeStyle = x % 5 === 0 ? '#323e4b' : '#242e39';
      c.beginPath(); c.moveTo(...this.px(x, b.y0)); c.lineTo(...this.px(x, b.y1)); c.stroke();
    }
    for (let y = Math.ceil(b.y0); y <= b.y1; y++) {
      c.strokeStyle = y % 5 === 0 ? '#323e4b' : '#242e39';
      c.beginPath(); c.moveTo(...this.px(b.x0, y)); c.lineTo(...this.px(b.x1, y)); c.stroke();
    }
    // Camera views, clipped to the map.
    c.save();
    c.beginPath();
    c.rect(...this.px(b.x0, b.y1), (b.x1 - b.x0) * this.scale, (b.y1 - b.y0) * this.scale);
    c.clip();
    for (const cam of s.cameras) {
      if (!cam.fov || cam.fov.length < 3) continue;
      const bad = healthOf[cam.id] === 'CAMERA_DOWN' || healthOf[cam.id] === 'CAMERA_FROZEN';
      c.fillStyle = bad ? 'rgba(248,81,73,0.07)' : 'rgba(255,255,255,0.045)';
      c.strokeStyle = bad ? 'rgba(248,81,73,0.35)' : 'rgba(255,255,255,0.13)';
      this.poly([cam.position, ...cam.fov], true);
      c.fill(); c.stroke();
    }
    c.restore();
    // Area.
    c.strokeStyle = '#6b7785';
    c.setLineDash([6, 4]);
    this.poly([{x: s.min_x, y: s.min_y}, {x: s.max_x, y: s.min_y}, {x: s.max_x, y: s.max_y}, {x: s.min_x, y: s.max_y}], true);
    c.stroke();
    c.setLineDash([]);
    // Zones (red while an alarm of theirs is active).
    c.font = '12px system-ui, sans-serif';
    for (const z of s.zones) {
      const alarmed = active.some((a) => a.alarm.zone_id === z.id);
      c.fillStyle = alarmed ? 'rgba(248,81,73,0.35)' : 'rgba(200,150,60,0.22)';
      c.strokeStyle = alarmed ? '#f85149' : '#c8963c';
      this.poly(z.points, true);
      c.fill(); c.stroke();
      const [lx, ly] = this.px(z.points[0].x || 0, z.points[0].y || 0);
      c.fillStyle = alarmed ? '#ffb3ad' : '#e0b870';
      c.fillText(z.name || z.id, lx + 4, ly - 5);
    }
    // Tripwires, with an arrow for a->b (to the right of a->b).
    for (const w of s.tripwires) {
      const alarmed = active.some((a) => a.alarm.zone_id === w.id);
      c.strokeStyle = alarmed ? '#f85149' : '#f0c83c';
      c.lineWidth = alarmed ? 4 : 2.5;
      this.poly([w.a, w.b], false);
      c.stroke();
      const ax = w.a.x || 0, ay = w.a.y || 0, bx = w.b.x || 0, by = w.b.y || 0;
      const n = Math.hypot(bx - ax, by - ay) || 1, mx = (ax + bx) / 2, my = (ay + by) / 2;
      const tx = mx + 0.6 * (by - ay) / n, ty = my - 0.6 * (bx - ax) / n;
      c.lineWidth = 1.5;
      this.poly([{x: mx, y: my}, {x: tx, y: ty}], false);
      c.stroke();
      const [px, py] = this.px(bx, by);
      c.fillStyle = c.strokeStyle;
      c.fillText((w.name || w.id) + ' a\u2192b', px + 6, py);
      c.lineWidth = 1;
    }
    // Cameras.
    for (const cam of s.cameras) {
      if (!cam.position) continue;
      const [x, y] = this.px(cam.position.x, cam.position.y);
      const h = healthOf[cam.id];
      c.fillStyle = h === 'CAMERA_UP' ? '#d9e2ec' : h === 'CAMERA_WAITING' || !h ? '#d29922' : '#f85149';
      c.fillRect(x - 6, y - 6, 12, 12);
      c.fillText(cam.id + (h === 'CAMERA_DOWN' ? ' DOWN' : h === 'CAMERA_FROZEN' ? ' FROZEN' : ''), x + 9, y - 7);
    }
    // Alarm places.
    const alarmedTargets = new Set();
    for (const a of active) {
      for (const id of a.alarm.target_ids || []) alarmedTargets.add(String(id));
      if (!a.alarm.where || (a.alarm.rule_kind === 'camera_health')) continue;
      const [x, y] = this.px(a.alarm.where.x || 0, a.alarm.where.y || 0);
      c.strokeStyle = P.selected === a.alarm.alarm_id ? '#ffffff' : '#f85149';
      c.lineWidth = 2;
      c.beginPath(); c.moveTo(x - 7, y - 7); c.lineTo(x + 7, y + 7); c.moveTo(x + 7, y - 7); c.lineTo(x - 7, y + 7); c.stroke();
    }
    // Targets: path, body, id; coasting ones hollow and dashed.
    const targets = P.targets ? P.targets.targets : [];
    const selected = P.alarms.alarms.find((a) => a.alarm.alarm_id === P.selected);
    const selectedTargets = new Set((selected ? selected.alarm.target_ids || [] : []).map(String));
    for (const t of targets) {
      const col = colourOf(t.id);
      if (t.path && t.path.length > 1) {
        c.strokeStyle = col;
        c.globalAlpha = 0.55;
        c.lineWidth = 1.5;
        this.poly(t.path, false);
        c.stroke();
        c.globalAlpha = 1;
      }
      const [x, y] = this.px(t.position.x || 0, t.position.y || 0);
      const r = Math.max(5, 0.25 * this.scale);
      const coasting = t.state === 'TARGET_COASTING';
      c.beginPath();
      c.arc(x, y, r, 0, 2 * Math.PI);
      if (coasting) {
        c.setLineDash([3, 3]);
        c.strokeStyle = col;
        c.lineWidth = 2;
        c.stroke();
        c.setLineDash([]);
      } else {
        c.fillStyle = t.state === 'TARGET_TENTATIVE' ? 'rgba(150,150,150,0.6)' : col;
        c.fill();
      }
      if (alarmedTargets.has(String(t.id)) || selectedTargets.has(String(t.id))) {
        c.strokeStyle = selectedTargets.has(String(t.id)) ? '#ffffff' : '#f85149';
        c.lineWidth = 2.5;
        c.beginPath();
        c.arc(x, y, r + 5, 0, 2 * Math.PI);
        c.stroke();
      }
      c.fillStyle = '#ffffff';
      c.fillText('#' + t.id + (coasting ? ' (coasting)' : ''), x + r + 3, y - r);
    }
    c.lineWidth = 1;
    const shown = targets.filter((t) => t.state === 'TARGET_CONFIRMED' || t.state === 'TARGET_COASTING');
    this.canvas.dataset.targets = String(shown.length);
    this.canvas.dataset.step = String(P.targets ? num(P.targets.step) : 0);
    this.canvas.dataset.positions = shown.map((t) => `${t.id}:${(t.position.x || 0).toFixed(2)},${(t.position.y || 0).toFixed(2)}`).join(' ');
    $('map-info').textContent = P.targets
      ? `step ${num(P.targets.step)}, ${shown.length} target(s), ${clock(P.targets.time_ns)}` : 'no fusion step yet';
  }
}

// ------------------------------------------------------------------ alarms

function explain(a) {
  const al = a.alarm, ev = al.evidence || {};
  const facts = [
    ['rule', `${al.rule_id} (${al.rule_kind})`],
    ['severity', (al.severity || '').toLowerCase()],
    ['state', `${al.state}${a.active ? '' : ' at ' + clock(a.cleared_ns)}`],
    ['raised', clock(al.raised_time_ns)],
    ['updates', String(al.update_count || 0)],
    ['targets', (al.target_ids || []).map((t) => '#' + t).join(', ') || '-'],
    ['where', al.where ? `(${(al.where.x || 0).toFixed(1)}, ${(al.where.y || 0).toFixed(1)}) m` : '-'],
    ['cameras', (ev.cameras || []).join(', ') || '-'],
  ];
  if (ev.threshold) facts.push(['measured', `${(ev.value || 0).toFixed(2)} (threshold ${ev.threshold})`]);
  if (ev.direction) facts.push(['direction', ev.direction]);
  // The residual of the alarm's target in the latest step, when it is still tracked.
  const t = P.targets && P.targets.targets.find((x) => (al.target_ids || []).map(String).includes(String(x.id)));
  if (t) facts.push(['residual', `${(t.residual_px || 0).toFixed(1)} px over ${(t.cameras || []).join(', ')}`]);
  if (al.message) facts.push(['message', al.message]);
  return facts;
}

function renderAlarms() {
  const list = $('alarms');
  list.textContent = '';
  const all = P.alarms.alarms || [];
  if (all.length === 0) list.append(el('li', {class: 'empty'}, 'no alarm'));
  for (const a of all) {
    const al = a.alarm;
    const li = el('li', {
      class: 'alarm ' + (a.active ? 'active' : 'cleared') + (P.selected === al.alarm_id ? ' selected' : ''),
      'data-alarm-id': al.alarm_id, 'data-rule': al.rule_id, 'data-active': String(a.active),
      'data-acked': String(!!a.acknowledged), 'data-snapshot': String(!!a.has_snapshot),
    },
    el('span', {}, clock(al.raised_time_ns)),
    el('span', {}, el('span', {class: 'sev ' + (al.severity || '').toLowerCase()}, (al.severity || '').toLowerCase()), ' ',
       al.rule_id, ' ', el('span', {class: 'muted'}, (al.target_ids || []).map((t) => '#' + t).join(','))),
    el('span', {class: 'state'}, a.acknowledged ? '\u2713 ' + a.acknowledged_by : (a.active ? 'unacknowledged' : 'cleared')));
    li.addEventListener('click', () => select(al.alarm_id));
    list.append(li);
  }
  $('alarm-counts').textContent = `${P.alarms.active || 0} active, ${P.alarms.unacknowledged || 0} unacknowledged`;
  $('summary').textContent = `${P.alarms.active || 0} active alarm(s)`;
  renderDetail();
}

let detailShown = null;  // alarm id whose snapshot is loaded
function renderDetail() {
  const box = $('alarm-detail');
  const a = (P.alarms.alarms || []).find((x) => x.alarm.alarm_id === P.selected);
  if (!a) {
    box.hidden = true;
    return;
  }
  box.hidden = false;
  box.dataset.alarmId = a.alarm.alarm_id;
  box.dataset.acked = String(!!a.acknowledged);
  $('detail-title').textContent = `${a.alarm.rule_id}: ${a.alarm.message || a.alarm.rule_kind}`;
  const img = $('detail-snapshot');
  if (a.has_snapshot && detailShown !== a.alarm.alarm_id) {
    img.src = `/api/alarms/${encodeURIComponent(a.alarm.alarm_id)}/snapshot.jpg`;
    detailShown = a.alarm.alarm_id;
  }
  img.hidden = !a.has_snapshot;
  $('detail-nosnap').hidden = !!a.has_snapshot;
  const dl = $('detail-facts');
  dl.textContent = '';
  for (const [k, v] of explain(a)) dl.append(el('dt', {}, k), el('dd', {}, v));
  const acks = $('detail-acks');
  acks.textContent = '';
  for (const n of a.acks || []) {
    acks.append(el('li', {class: n.kind === 'ACKNOWLEDGE' ? 'ack' : 'comment'},
      clock(n.time_ns), ' ', el('span', {class: 'who'}, n.user), ' ',
      n.kind === 'ACKNOWLEDGE' ? 'acknowledged' : 'commented', n.comment ? ': ' + n.comment : ''));
  }
  $('ack').disabled = !!a.acknowledged;
  $('ack').textContent = a.acknowledged ? 'Acknowledged by ' + a.acknowledged_by : 'Acknowledge';
}

function select(id) {
  P.selected = P.selected === id ? null : id;
  $('detail-error').textContent = '';
  renderAlarms();
  map.draw();
}

async function post(path, body) {
  const r = await fetch(path, {
    method: 'POST',
    headers: {'Content-Type': 'application/json', 'X-Panoptes-Csrf': P.site.csrf},
    body: JSON.stringify(body),
  });
  if (r.status === 401) location.href = '/login.html';
  const j = await r.json().catch(() => ({}));
  if (!r.ok) throw new Error(j.error || String(r.status));
  return j;
}

async function note(kind) {
  if (!P.selected) return;
  const input = $('comment');
  try {
    await post(`/api/alarms/${encodeURIComponent(P.selected)}/${kind}`, {comment: input.value});
    input.value = '';
    $('detail-error').textContent = '';
  } catch (e) {
    $('detail-error').textContent = e.message;
  }
}

// ------------------------------------------------------------------ cameras

const cams = {};  // id -> {root, img, veil, figs, url}

function buildCameras() {
  const grid = $('cameras');
  grid.textContent = '';
  for (const c of P.site.cameras) {
    const img = el('img', {alt: c.id});
    const veil = el('div', {class: 'veil'}, 'waiting');
    const badge = el('span', {class: 'badge'}, '?');
    const figs = el('span', {class: 'figs'});
    const root = el('div', {class: 'camera', 'data-camera': c.id, 'data-health': '', 'data-pictures': '0'},
      el('div', {class: 'pic'}, img, veil), el('div', {class: 'bar'}, el('span', {class: 'name'}, c.id), badge, figs));
    root.addEventListener('click', () => openBig(c.id));
    grid.append(root);
    cams[c.id] = {root, img, veil, badge, figs, url: null};
    P.pictures[c.id] = 0;
    pictureLoop(c.id);
  }
}

function renderCameras() {
  if (!P.health) return;
  for (const c of P.health.cameras) {
    const v = cams[c.id];
    if (!v) continue;
    const h = c.health || 'CAMERA_HEALTH_UNSPECIFIED';
    v.root.className = 'camera ' + h;
    v.root.dataset.health = h;
    v.badge.className = 'badge ' + h;
    v.badge.textContent = h.replace('CAMERA_', '').toLowerCase();
    v.veil.textContent = h === 'CAMERA_UP' ? '' : `${h.replace('CAMERA_', '')}: ${c.reason || ''}`;
    const shown = P.pictures[c.id] || 0;
    const since = P.pictureFirst[c.id];
    const rate = since && shown > 1 ? (shown - 1) / ((performance.now() - since) / 1000) : 0;
    v.figs.textContent = `camera ${num(c.fps).toFixed(1)} fps · tracker ${num(c.tracker_fps).toFixed(1)} fps · ` +
      `${c.tracks || 0} track(s) · view ${rate.toFixed(1)}/s`;
    if (P.big === c.id) $('big-info').textContent = `${h.replace('CAMERA_', '').toLowerCase()} ${c.reason || ''} · ${v.figs.textContent}`;
  }
}

// Pictures one after the other: the console answers when a frame newer than
// ours is there and this viewer's pace allows (console.jpeg_max_fps).
async function pictureLoop(id) {
  let after = 0;
  for (;;) {
    const big = P.big === id;
    if (P.big && !big) {  // a camera is shown large: the others rest
      await sleep(300);
      continue;
    }
    const width = big ? 0 : 480;
    try {
      const r = await fetch(`/api/cameras/${encodeURIComponent(id)}/frame.jpg?after=${after}&v=${viewer}` + (width ? `&width=${width}` : ''),
        {cache: 'no-store'});
      if (r.status === 200) {
        const blob = await r.blob();
        after = Number(r.headers.get('X-Frame-Seq')) || 0;
        const url = URL.createObjectURL(blob);
        const v = cams[id];
        const target = big ? $('big-img') : v.img;
        const old = big ? target.dataset.url : v.url;
        target.src = url;
        if (big) target.dataset.url = url; else v.url = url;
        if (old) setTimeout(() => URL.revokeObjectURL(old), 1000);
        P.pictures[id] = (P.pictures[id] || 0) + 1;
        if (!P.pictureFirst[id]) P.pictureFirst[id] = performance.now();
        v.root.dataset.pictures = String(P.pictures[id]);
      } else if (r.status === 401) {
        location.href = '/login.html';
        return;
      } else if (r.status !== 204) {
        await sleep(1000);
      }
    } catch (e) {
      await sleep(1000);
    }
  }
}

function openBig(id) {
  P.big = id;
  $('big-title').textContent = id;
  $('big').hidden = false;
  renderCameras();
}

function closeBig() {
  P.big = null;
  $('big').hidden = true;
}

// ------------------------------------------------------------------ nodes

function renderNodes() {
  if (!P.health) return;
  const body = $('nodes').tBodies[0];
  body.textContent = '';
  const nodes = [...P.health.nodes].sort((a, b) => a.status.node_id.localeCompare(b.status.node_id));
  for (const n of nodes) {
    const s = n.status;
    const rates = (s.topics || []).filter((t) => num(t.rate_hz) > 0)
      .map((t) => `${t.topic.replace('panoptes/', '')} ${t.direction} ${num(t.rate_hz).toFixed(1)}/s`).join(', ');
    const drops = (s.topics || []).reduce((sum, t) => sum + num(t.drops), 0);
    const state = n.up ? s.state : 'gone';
    body.append(el('tr', {class: n.up ? '' : 'down', 'data-node': s.node_id, 'data-state': state},
      el('td', {}, s.node_id), el('td', {}, s.role), el('td', {}, el('span', {class: 'badge ' + state}, state.toLowerCase())),
      el('td', {}, s.host), el('td', {}, s.dds_vendor), el('td', {}, num(s.cpu_percent).toFixed(0) + ' %'),
      el('td', {}, (num(s.rss_bytes) / 1048576).toFixed(0) + ' MB'),
      el('td', {}, num(s.latency_p50_ms) || num(s.latency_p99_ms) ? `${num(s.latency_p50_ms).toFixed(0)} / ${num(s.latency_p99_ms).toFixed(0)} ms` : '-'),
      el('td', {}, rates || '-'), el('td', {}, String(drops)),
      el('td', {class: 'detail'}, (n.up ? '' : `no status for ${num(n.age_s).toFixed(0)} s. `) + (s.detail || ''))));
  }
  const r = $('ready');
  r.textContent = P.health.ready ? 'every expected node reports' : 'missing: ' + (P.health.missing_nodes || []).join(', ');
  r.className = P.health.ready ? '' : 'error';
}

// ------------------------------------------------------------------ events

const map = new MapView($('map'));

function connect() {
  const es = new EventSource('/api/events');
  const link = $('link');
  es.onopen = () => { link.textContent = 'live'; link.className = 'badge ok'; };
  es.onerror = async () => {
    link.textContent = 'reconnecting';
    link.className = 'badge off';
    const r = await fetch('/api/site', {cache: 'no-store'}).catch(() => null);
    if (r && r.status === 401) location.href = '/login.html';
  };
  es.addEventListener('targets', (ev) => {
    P.targets = JSON.parse(ev.data);
    P.events.targets++;
    map.draw();
    const now = Date.now();
    if (num(P.targets.time_ns)) keep(P.latency.capture, now - num(P.targets.time_ns) / 1e6);
    if (num(P.targets.sent_ns)) keep(P.latency.console, now - num(P.targets.sent_ns) / 1e6);
  });
  es.addEventListener('alarms', (ev) => {
    P.alarms = JSON.parse(ev.data);
    P.events.alarms++;
    renderAlarms();
    map.draw();
  });
  es.addEventListener('health', (ev) => {
    P.health = JSON.parse(ev.data);
    P.events.health++;
    renderCameras();
    renderNodes();
    map.draw();
  });
}

async function main() {
  const r = await fetch('/api/site', {cache: 'no-store'});
  if (r.status === 401) {
    location.href = '/login.html';
    return;
  }
  P.site = await r.json();
  $('site-name').textContent = P.site.name;
  if (P.site.user && P.site.user !== 'operator') {
    $('user').textContent = P.site.user;
    $('logout').hidden = false;
  }
  $('logout').addEventListener('click', async () => {
    await post('/api/logout', {}).catch(() => null);
    location.href = '/login.html';
  });
  $('ack').addEventListener('click', () => note('ack'));
  $('add-comment').addEventListener('click', () => note('comment'));
  $('comment').addEventListener('keydown', (e) => { if (e.key === 'Enter') note('comment'); });
  $('detail-close').addEventListener('click', () => select(P.selected));
  $('big-close').addEventListener('click', closeBig);
  $('big').addEventListener('click', (e) => { if (e.target === $('big')) closeBig(); });
  document.addEventListener('keydown', (e) => { if (e.key === 'Escape') closeBig(); });
  buildCameras();
  map.draw();
  connect();
}

main();
