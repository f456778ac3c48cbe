/* slamnav viewer: draws the embedded payload on a Canvas 2D. No external library.
   Units in the payload: mm, mrad, ms (integers); null = no value. */
(function () {
  'use strict';
  var P = JSON.parse(document.getElementById('slamnav-data').textContent);
  var M = 0.001;
  function arr(a) {            // mm ints -> metres (null -> NaN)
    if (!a) return null;
    var out = new Float64Array(a.length);
    for (var i = 0; i < a.length; i++) out[i] = a[i] === null ? NaN : a[i] * M;
    return out;
  }
  var FR = P.frames;
  var F = FR.t.length;
  var ft = arr(FR.t), fx = arr(FR.x), fy = arr(FR.y), fth = arr(FR.th);
  var fea = arr(FR.ea), feb = arr(FR.eb), feang = arr(FR.eang);
  var T = P.truth ? {x: arr(P.truth.x), y: arr(P.truth.y), th: arr(P.truth.th),
    trajT: arr(P.truth.trajT), trajX: arr(P.truth.trajX), trajY: arr(P.truth.trajY)} : null;
  var snaps = (P.map.snaps || []).map(function (s) {
    return {t: s.t * M, x: arr(s.x), y: arr(s.y), a: arr(s.a), b: arr(s.b), ang: arr(s.ang)};
  });
  var TL = P.trueLandmarks ? {x: arr(P.trueLandmarks.x), y: arr(P.trueLandmarks.y)} : null;
  var R = P.rays ? {off: P.rays.off, r: arr(P.rays.r), b: arr(P.rays.b), so: arr(P.rays.sensor || [0, 0, 0])} : null;
  var TRACKS = {};
  Object.keys(P.tracks || {}).forEach(function (k) { TRACKS[k] = {t: arr(P.tracks[k].t), x: arr(P.tracks[k].x), y: arr(P.tracks[k].y)}; });
  var PATHS = {};
  Object.keys(P.paths || {}).forEach(function (k) { PATHS[k] = {x: arr(P.paths[k].x), y: arr(P.paths[k].y)}; });

  var COL = {estimate: '#1f66b4', truth: '#2a9d2a', landmarks: '#e07b00', trueLandmarks: '#222',
    rays: 'rgba(214,39,40,0.65)', path: '#8e44ad', path_to_goal: '#8e44ad', route_home: '#8c564b', path_home: '#d6338a',
    dead: 'rgba(220,30,30,0.45)', dead_reckoning: '#7f7f7f', occupied: '#333', unknown: '#cdcdcd'};

  var AXL = 44, AXB = 20;   // the map's left and bottom axis strips, px

  // ---------------------------------------------------------------- layers
  var LAYERS = [];
  function addLayer(key, label, colour, on) { LAYERS.push({key: key, label: label, colour: colour, on: on}); }
  if (P.grids.occupancy) addLayer('occupancy', 'occupancy grid', COL.occupied, true);
  // the field's heat map hides the map under it: off until asked for
  if (P.grids.field) addLayer('field', 'potential field', 'linear-gradient(90deg,#440154,#21918c,#fde725)', false);
  if (P.grids.value) addLayer('value', 'DP cost-to-go', 'linear-gradient(90deg,#440154,#21918c,#fde725)', !P.grids.field);
  if (P.grids.dead) addLayer('dead', 'dead zones', COL.dead, true);
  if (T) addLayer('truth', 'true robot', COL.truth, true);
  var robotLabel = {truth: 'true robot (no estimate)', path: 'robot on path.csv'}[P.robotSource] || 'estimated robot + 2σ';
  if (P.robotSource === 'truth') COL.estimate = COL.truth;
  addLayer('estimate', robotLabel, COL.estimate, true);
  addLayer('trajectories', 'trajectories', 'linear-gradient(90deg,' + COL.estimate + ' 50%,' + COL.truth + ' 50%)', true);
  if (snaps.length) addLayer('landmarks', 'map landmarks', COL.landmarks, true);
  if (snaps.length) addLayer('ellipses', 'landmark 2σ ellipses', COL.landmarks, true);
  if (TL) addLayer('trueLandmarks', 'true landmarks', COL.trueLandmarks, true);
  if (R) addLayer('rays', 'observations (rays)', COL.rays, true);
  Object.keys(TRACKS).forEach(function (k) { addLayer(k, k.replace(/_/g, ' '), COL[k] || '#7f7f7f', true); });
  Object.keys(PATHS).forEach(function (k) { addLayer(k, k.replace(/_/g, ' '), COL[k] || '#555', true); });
  var on = {};
  LAYERS.forEach(function (L) { on[L.key] = L.on; });

  // ---------------------------------------------------------------- grids -> offscreen canvases
  function lut() {   // viridis-like ramp, 255 entries
    var stops = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
    var out = [];
    for (var i = 0; i < 255; i++) {
      var u = i / 254 * (stops.length - 1), k = Math.min(Math.floor(u), stops.length - 2), f = u - k;
      out.push([0, 1, 2].map(function (c) { return Math.round(stops[k][c] * (1 - f) + stops[k + 1][c] * f); }));
    }
    return out;
  }
  var LUT = lut();
  var GRID = {};
  Object.keys(P.grids).forEach(function (key) {
    var g = P.grids[key];
    var bin = atob(g.data), n = bin.length;
    var c = document.createElement('canvas');
    c.width = g.w; c.height = g.h;
    var cx = c.getContext('2d');
    var img = cx.createImageData(g.w, g.h);
    for (var r = 0; r < g.h; r++) {
      for (var q = 0; q < g.w; q++) {
        var src = r * g.w + q;                 // row r = ys[r] (y increasing)
        var dst = ((g.h - 1 - r) * g.w + q) * 4; // image rows top-down
        var v = src < n ? bin.charCodeAt(src) : 255;
        if (v === 255) { img.data[dst + 3] = 0; continue; }
        if (g.kind === 'mask') { img.data[dst] = 220; img.data[dst + 1] = 30; img.data[dst + 2] = 30; img.data[dst + 3] = 255; }
        else if (g.kind === 'occupancy') { var o = v >= 128 ? 51 : 205; img.data[dst] = o; img.data[dst + 1] = o; img.data[dst + 2] = o; img.data[dst + 3] = 255; }
        else { var rgb = LUT[v]; img.data[dst] = rgb[0]; img.data[dst + 1] = rgb[1]; img.data[dst + 2] = rgb[2]; img.data[dst + 3] = 255; }
      }
    }
    cx.putImageData(img, 0, 0);
    GRID[key] = {g: g, canvas: c};
  });

  // ---------------------------------------------------------------- DOM
  var $ = function (id) { return document.getElementById(id); };
  var canvas = $('map'), ctx = canvas.getContext('2d');
  var slider = $('slider'), playBtn = $('play'), speedSel = $('speed'), tlabel = $('tlabel');
  slider.max = String(F - 1);

  var layersDiv = $('layers');
  LAYERS.forEach(function (L) {
    var lab = document.createElement('label');
    var cb = document.createElement('input');
    cb.type = 'checkbox'; cb.checked = L.on; cb.id = 'layer-' + L.key; cb.dataset.layer = L.key;
    cb.addEventListener('change', function () { on[L.key] = cb.checked; requestDraw(); });
    var sw = document.createElement('span'); sw.className = 'sw'; sw.style.background = L.colour;
    lab.appendChild(cb); lab.appendChild(sw); lab.appendChild(document.createTextNode(L.label));
    layersDiv.appendChild(lab);
  });

  var t0 = ft[0], t1 = ft[F - 1], dur = t1 - t0;
  var SPEEDS = [0.25, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500];
  var defSpeed = 1;
  for (var si = 0; si < SPEEDS.length; si++) { defSpeed = SPEEDS[si]; if (dur / SPEEDS[si] <= 40) break; }
  SPEEDS.forEach(function (s) {
    var o = document.createElement('option'); o.value = String(s); o.textContent = s + '×';
    if (s === defSpeed) o.selected = true;
    speedSel.appendChild(o);
  });

  // info table
  var info = $('info');
  Object.keys(P.info || {}).forEach(function (sec) {
    var d = P.info[sec];
    Object.keys(d).forEach(function (k) {
      var tr = document.createElement('tr');
      var a = document.createElement('td'); a.textContent = sec === 'summary' ? k : sec + '.' + k;
      var b = document.createElement('td'); b.textContent = String(d[k]);
      tr.appendChild(a); tr.appendChild(b); info.appendChild(tr);
    });
  });
  (P.notes || []).forEach(function (n) {
    var el = document.createElement('p'); el.className = 'note'; el.textContent = n; $('notes').appendChild(el);
  });
  $('files').textContent = 'files: ' + (P.filesUsed || []).join(', ') + ' · ' + P.nPoses + ' poses, ' + F + ' frames' +
    (P.rays ? ', ' + P.rays.nObs + ' observations' : '') + ' · map: ' + P.map.mode;

  // ---------------------------------------------------------------- view transform
  var view = {s: 1, ox: 0, oy: 0}, W = 1, H = 1, dpr = 1;
  function sx(x) { return view.ox + view.s * x; }
  function sy(y) { return view.oy - view.s * y; }
  function fit() {
    var b = P.bounds, bw = Math.max(b[2] - b[0], 1e-6), bh = Math.max(b[3] - b[1], 1e-6);
    // fit into the area right of and above the axis strips
    var aw = Math.max(W - AXL, 1), ah = Math.max(H - AXB, 1);
    view.s = Math.min(aw / bw, ah / bh);
    view.ox = AXL + aw / 2 - view.s * (b[0] + b[2]) / 2;
    view.oy = ah / 2 + view.s * (b[1] + b[3]) / 2;
    requestDraw();
  }
  function resize() {
    var r = canvas.getBoundingClientRect();
    dpr = window.devicePixelRatio || 1;
    var nw = Math.max(1, Math.round(r.width)), nh = Math.max(1, Math.round(r.height));
    var first = W === 1 && H === 1;
    // keep the centre in place on resize
    var cxw = (W / 2 - view.ox) / view.s, cyw = (view.oy - H / 2) / view.s;
    W = nw; H = nh;
    canvas.width = Math.round(W * dpr); canvas.height = Math.round(H * dpr);
    if (first) fit(); else { view.ox = W / 2 - view.s * cxw; view.oy = H / 2 + view.s * cyw; }
    sizePlots();
    requestDraw();
  }

  // ---------------------------------------------------------------- state
  var frame = 0, playing = false, simT = t0, lastTs = null;
  var drawn = {};
  var pending = false;
  function requestDraw() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(function () { pending = false; draw(); });
  }
  function bisect(a, v) {     // last index with a[i] <= v (or 0)
    var lo = 0, hi = a.length - 1;
    if (!(hi >= 0) || v < a[0]) return 0;
    while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (a[mid] <= v) lo = mid; else hi = mid - 1; }
    return lo;
  }
  function setFrame(i) {
    i = Math.max(0, Math.min(F - 1, Math.round(+i || 0)));
    frame = i;
    slider.value = String(i);
    if (!playing) simT = ft[i];
    updateNow();
    draw();
    drawPlotCursors();
  }

  // ---------------------------------------------------------------- drawing
  function polyline(xs, ys, n, colour, width, dash) {
    ctx.beginPath();
    var pen = false, cnt = 0;
    for (var i = 0; i < n; i++) {
      var x = xs[i], y = ys[i];
      if (!(x === x && y === y)) { pen = false; continue; }
      if (pen) ctx.lineTo(sx(x), sy(y)); else { ctx.moveTo(sx(x), sy(y)); pen = true; }
      cnt++;
    }
    ctx.strokeStyle = colour; ctx.lineWidth = width; ctx.setLineDash(dash || []);
    ctx.stroke(); ctx.setLineDash([]);
    return cnt;
  }
  function robot(x, y, th, colour, filled) {
    var px = sx(x), py = sy(y), L = 13;
    ctx.save();
    ctx.translate(px, py); ctx.rotate(-th);
    ctx.beginPath(); ctx.moveTo(L, 0); ctx.lineTo(-L * 0.6, L * 0.55); ctx.lineTo(-L * 0.3, 0); ctx.lineTo(-L * 0.6, -L * 0.55); ctx.closePath();
    ctx.lineWidth = 2; ctx.strokeStyle = colour;
    if (filled) { ctx.fillStyle = colour; ctx.fill(); } else { ctx.fillStyle = 'rgba(255,255,255,0.7)'; ctx.fill(); }
    ctx.stroke();
    ctx.restore();
  }
  function niceStep(px) {    // a 1-2-5 step in metres about px pixels long
    var target = px / view.s, p = Math.pow(10, Math.floor(Math.log10(target))), st = p;
    [1, 2, 5, 10].forEach(function (m) { if (m * p <= target) st = m * p; });
    return st;
  }
  function tickText(v, st) { var d = st >= 1 ? 0 : Math.min(6, Math.ceil(-Math.log10(st))); return (Math.abs(v) < st / 2 ? 0 : v).toFixed(d); }
  function axesGrid() {      // light metric grid lines under the data
    var st = niceStep(90), xa = -view.ox / view.s, xb = (W - view.ox) / view.s;
    var ya = (view.oy - H) / view.s, yb = view.oy / view.s, x, y;
    ctx.strokeStyle = 'rgba(0,0,0,0.09)'; ctx.lineWidth = 1; ctx.beginPath();
    for (x = Math.ceil(xa / st) * st; x <= xb; x += st) { ctx.moveTo(Math.round(sx(x)) + 0.5, 0); ctx.lineTo(Math.round(sx(x)) + 0.5, H); }
    for (y = Math.ceil(ya / st) * st; y <= yb; y += st) { ctx.moveTo(0, Math.round(sy(y)) + 0.5); ctx.lineTo(W, Math.round(sy(y)) + 0.5); }
    ctx.stroke();
    return st;
  }
  function axesLabels(st) {  // tick labels in strips along the left and bottom edges
    var xa = -view.ox / view.s, xb = (W - view.ox) / view.s, ya = (view.oy - H) / view.s, yb = view.oy / view.s;
    var nx = 0, ny = 0, x, y;
    ctx.fillStyle = 'rgba(255,255,255,0.85)'; ctx.fillRect(0, H - AXB, W, AXB); ctx.fillRect(0, 0, AXL, H - AXB);
    ctx.strokeStyle = '#888'; ctx.lineWidth = 1; ctx.beginPath();
    ctx.moveTo(AXL + 0.5, 0); ctx.lineTo(AXL + 0.5, H - AXB + 0.5); ctx.lineTo(W, H - AXB + 0.5); ctx.stroke();
    ctx.fillStyle = '#333'; ctx.font = '11px sans-serif'; ctx.textBaseline = 'middle';
    ctx.textAlign = 'center';
    for (x = Math.ceil(xa / st) * st; x <= xb; x += st) {
      var px = sx(x); if (px < AXL + 12 || px > W - 40) continue;
      ctx.fillText(tickText(x, st), px, H - AXB / 2); nx++;
    }
    ctx.textAlign = 'right';
    for (y = Math.ceil(ya / st) * st; y <= yb; y += st) {
      var py = sy(y); if (py < 10 || py > H - AXB - 6) continue;
      ctx.fillText(tickText(y, st), AXL - 4, py); ny++;
    }
    ctx.font = 'italic 11px sans-serif'; ctx.textAlign = 'right'; ctx.fillText('x [m]', W - 6, H - AXB / 2);
    ctx.textAlign = 'left'; ctx.fillText('y [m]', 4, 9);
    ctx.textAlign = 'start'; ctx.textBaseline = 'alphabetic';
    return {step: st, xTicks: nx, yTicks: ny};
  }
  // legend entries: [layer key, label, swatch kind, colour]
  function legendItems() {
    var it = [];
    function add(k, label, kind, colour) { if (on[k]) it.push([k, label, kind, colour]); }
    if (GRID.occupancy) { add('occupancy', 'occupied cells', 'box', COL.occupied); add('occupancy', 'unknown cells', 'box', COL.unknown); }
    if (GRID.field) add('field', 'potential field U', 'ramp');
    if (GRID.value) add('value', 'DP cost-to-go', 'ramp');
    if (GRID.dead) add('dead', 'dead zones', 'box', COL.dead);
    add('estimate', P.robotSource === 'poses.csv' ? 'estimated robot, 2σ' : robotLabel, 'robot', COL.estimate);
    if (T) add('truth', 'true robot', 'robotFilled', COL.truth);
    if (on.trajectories) {
      it.push(['trajectories', P.robotSource === 'poses.csv' ? 'estimated path' : 'path', 'line', COL.estimate]);
      if (T && P.robotSource !== 'truth') it.push(['trajectories', 'true path', 'dash', COL.truth]);
    }
    if (snaps.length) { add('landmarks', 'map landmarks', 'dot', COL.landmarks); add('ellipses', 'landmark 2σ', 'ring', COL.landmarks); }
    if (TL) add('trueLandmarks', 'true landmarks', 'cross', COL.trueLandmarks);
    if (R) add('rays', 'observations', 'line', COL.rays);
    Object.keys(TRACKS).forEach(function (k) { add(k, k.replace(/_/g, ' '), 'dots', COL[k] || '#7f7f7f'); });
    Object.keys(PATHS).forEach(function (k) { add(k, k.replace(/_/g, ' '), k === 'route_home' ? 'dash' : 'line', COL[k] || '#555'); });
    return it;
  }
  function legend() {
    var it = legendItems();
    if (!it.length) return [];
    var x0 = AXL + 8, y0 = 8, rowH = 16, w = 0;
    ctx.font = '11px sans-serif';
    it.forEach(function (e) { w = Math.max(w, ctx.measureText(e[1]).width); });
    ctx.fillStyle = 'rgba(255,255,255,0.85)'; ctx.strokeStyle = '#bbb'; ctx.lineWidth = 1;
    ctx.fillRect(x0, y0, w + 40, it.length * rowH + 8); ctx.strokeRect(x0 + 0.5, y0 + 0.5, w + 40, it.length * rowH + 8);
    it.forEach(function (e, k) {
      var cy = y0 + 4 + rowH * k + rowH / 2, a = x0 + 6, b = x0 + 28, c = e[3];
      ctx.save(); ctx.strokeStyle = c; ctx.fillStyle = c; ctx.lineWidth = 2;
      if (e[2] === 'ramp') {
        var g = ctx.createLinearGradient(a, 0, b, 0); g.addColorStop(0, '#440154'); g.addColorStop(0.5, '#21918c'); g.addColorStop(1, '#fde725');
        ctx.fillStyle = g; ctx.fillRect(a, cy - 5, b - a, 10);
      } else if (e[2] === 'box') { ctx.fillRect(a, cy - 5, b - a, 10); }
      else if (e[2] === 'dot') { ctx.beginPath(); ctx.arc((a + b) / 2, cy, 3, 0, 2 * Math.PI); ctx.fill(); }
      else if (e[2] === 'ring') { ctx.lineWidth = 1; ctx.beginPath(); ctx.ellipse((a + b) / 2, cy, 9, 5, 0, 0, 2 * Math.PI); ctx.stroke(); }
      else if (e[2] === 'cross') { ctx.lineWidth = 1.2; ctx.beginPath(); var m = (a + b) / 2; ctx.moveTo(m - 4, cy); ctx.lineTo(m + 4, cy); ctx.moveTo(m, cy - 4); ctx.lineTo(m, cy + 4); ctx.stroke(); }
      else if (e[2] === 'robot' || e[2] === 'robotFilled') {
        ctx.translate((a + b) / 2, cy); ctx.beginPath(); ctx.moveTo(8, 0); ctx.lineTo(-5, 4.5); ctx.lineTo(-2.5, 0); ctx.lineTo(-5, -4.5); ctx.closePath();
        ctx.fillStyle = e[2] === 'robot' ? '#fff' : c; ctx.fill(); ctx.stroke();
      } else {
        ctx.setLineDash(e[2] === 'dash' ? [4, 3] : e[2] === 'dots' ? [2, 3] : []);
        ctx.beginPath(); ctx.moveTo(a, cy); ctx.lineTo(b, cy); ctx.stroke();
      }
      ctx.restore();
      ctx.fillStyle = '#222'; ctx.textBaseline = 'middle'; ctx.fillText(e[1], b + 6, cy); ctx.textBaseline = 'alphabetic';
    });
    return it.map(function (e) { return e[1]; });
  }
  function scaleBar() {
    var len = niceStep(110);
    var px = len * view.s, x0 = AXL + 12, y0 = H - AXB - 10;
    ctx.strokeStyle = '#333'; ctx.lineWidth = 2; ctx.beginPath();
    ctx.moveTo(x0, y0 - 4); ctx.lineTo(x0, y0); ctx.lineTo(x0 + px, y0); ctx.lineTo(x0 + px, y0 - 4); ctx.stroke();
    ctx.fillStyle = '#333'; ctx.font = '11px sans-serif';
    ctx.fillText((len >= 1 ? len : len.toPrecision(1)) + ' m', x0 + px + 5, y0);
  }
  function draw() {
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
    var i = frame, t = ft[i];
    var gridStep = axesGrid();
    drawn = {grids: 0, trueLandmarks: 0, landmarks: 0, ellipses: 0, rays: 0, paths: 0,
      estTraj: 0, truthTraj: 0, robot: null, truthRobot: null};
    // grids
    ['occupancy', 'field', 'value', 'dead'].forEach(function (k) {
      if (!GRID[k] || !on[k]) return;
      var g = GRID[k].g;
      ctx.imageSmoothingEnabled = false;
      ctx.globalAlpha = g.kind === 'mask' ? 0.45 : 0.75;
      ctx.drawImage(GRID[k].canvas, sx(g.x0), sy(g.y0 + g.h * g.dy), g.w * g.dx * view.s, g.h * g.dy * view.s);
      ctx.globalAlpha = 1;
      drawn.grids++;
    });
    // planned paths
    Object.keys(PATHS).forEach(function (k) {
      if (!on[k]) return;
      var p = PATHS[k];
      drawn.paths += polyline(p.x, p.y, p.x.length, COL[k] || '#555', 2.5, k === 'route_home' ? [7, 5] : null) > 0 ? 1 : 0;
    });
    // true landmarks
    if (TL && on.trueLandmarks) {
      ctx.strokeStyle = COL.trueLandmarks; ctx.lineWidth = 1.2; ctx.beginPath();
      for (var k = 0; k < TL.x.length; k++) {
        var px = sx(TL.x[k]), py = sy(TL.y[k]);
        ctx.moveTo(px - 4, py); ctx.lineTo(px + 4, py); ctx.moveTo(px, py - 4); ctx.lineTo(px, py + 4);
      }
      ctx.stroke(); drawn.trueLandmarks = TL.x.length;
    }
    // estimated map at this frame
    var si = P.map.ofFrame[i];
    if (si >= 0 && snaps[si]) {
      var S = snaps[si];
      if (on.ellipses) {
        ctx.strokeStyle = COL.landmarks; ctx.lineWidth = 1; ctx.beginPath();
        for (var e = 0; e < S.x.length; e++) {
          var ra = Math.max(S.a[e] * view.s, 0.5), rb = Math.max(S.b[e] * view.s, 0.5);
          ctx.moveTo(sx(S.x[e]) + ra * Math.cos(-S.ang[e]), sy(S.y[e]) + ra * Math.sin(-S.ang[e]));
          ctx.ellipse(sx(S.x[e]), sy(S.y[e]), ra, rb, -S.ang[e], 0, 2 * Math.PI);
        }
        ctx.stroke(); drawn.ellipses = S.x.length;
      }
      if (on.landmarks) {
        ctx.fillStyle = COL.landmarks; ctx.beginPath();
        for (var m = 0; m < S.x.length; m++) { ctx.moveTo(sx(S.x[m]) + 2.5, sy(S.y[m])); ctx.arc(sx(S.x[m]), sy(S.y[m]), 2.5, 0, 2 * Math.PI); }
        ctx.fill(); drawn.landmarks = S.x.length;
      }
    }
    // other timed tracks (dead reckoning) up to now
    drawn.tracks = 0;
    Object.keys(TRACKS).forEach(function (k) {
      if (!on[k]) return;
      var tk = TRACKS[k], n = tk.t.length && tk.t[0] <= t ? bisect(tk.t, t) + 1 : 0;
      if (polyline(tk.x, tk.y, n, COL[k] || '#7f7f7f', 1.3, [2, 3]) > 0) drawn.tracks++;
    });
    // trajectories up to now
    if (on.trajectories) {
      if (T) drawn.truthTraj = polyline(T.trajX, T.trajY, bisect(T.trajT, t) + (T.trajT[0] <= t ? 1 : 0), COL.truth, 1.5, [4, 3]);
      drawn.estTraj = polyline(fx, fy, i + 1, COL.estimate, 1.8);
    }
    // rays from the estimated pose
    if (R && on.rays) {
      var a0 = R.off[i], a1 = R.off[i + 1], c = Math.cos(fth[i]), s_ = Math.sin(fth[i]);
      // the sensor pose: robot pose composed with the configured offset
      var ox = fx[i] + c * R.so[0] - s_ * R.so[1], oy = fy[i] + s_ * R.so[0] + c * R.so[1];
      ctx.strokeStyle = COL.rays; ctx.lineWidth = 1; ctx.beginPath();
      for (var q = a0; q < a1; q++) {
        var ang = fth[i] + R.so[2] + R.b[q];
        ctx.moveTo(sx(ox), sy(oy));
        ctx.lineTo(sx(ox + R.r[q] * Math.cos(ang)), sy(oy + R.r[q] * Math.sin(ang)));
      }
      ctx.stroke(); drawn.rays = a1 - a0; drawn.rayOrigin = {x: ox, y: oy};
    }
    // robots
    if (T && on.truth && T.x[i] === T.x[i]) {
      if (T.th && T.th[i] === T.th[i]) robot(T.x[i], T.y[i], T.th[i], COL.truth, true);
      else {   // position-only truth (GPS): a dot, no heading
        ctx.beginPath(); ctx.arc(sx(T.x[i]), sy(T.y[i]), 6, 0, 2 * Math.PI); ctx.fillStyle = COL.truth; ctx.fill();
      }
      drawn.truthRobot = {x: T.x[i], y: T.y[i], th: T.th ? T.th[i] : null};
    }
    if (on.estimate) {
      if (fea[i] > 0) {
        ctx.beginPath(); ctx.strokeStyle = COL.estimate; ctx.lineWidth = 1.5; ctx.setLineDash([5, 3]);
        ctx.ellipse(sx(fx[i]), sy(fy[i]), Math.max(fea[i] * view.s, 0.5), Math.max(feb[i] * view.s, 0.5), -feang[i], 0, 2 * Math.PI);
        ctx.stroke(); ctx.setLineDash([]);
      }
      robot(fx[i], fy[i], fth[i], COL.estimate, false);
      drawn.robot = {x: fx[i], y: fy[i], th: fth[i]};
    }
    drawn.axes = axesLabels(gridStep);
    scaleBar();
    drawn.legend = legend();
  }

  // ---------------------------------------------------------------- now panel
  var nowT = $('now');
  var RW = P.robotSource === 'poses.csv' ? 'estimate' : 'robot';
  function fmt(v, d) { return v === v && v !== null && v !== undefined ? v.toFixed(d) : '—'; }
  function updateNow() {
    var i = frame, rows = [['frame', (i + 1) + ' / ' + F], ['t', fmt(ft[i], 3) + ' s'],
      [RW + ' x, y', fmt(fx[i], 3) + ', ' + fmt(fy[i], 3) + ' m'], [RW + ' θ', fmt(fth[i], 3) + ' rad']];
    if (T) {
      rows.push(['truth x, y', fmt(T.x[i], 3) + ', ' + fmt(T.y[i], 3) + ' m']);
      if (T.th) rows.push(['truth θ', fmt(T.th[i], 3) + ' rad']);
      rows.push(['position error', fmt(Math.hypot(fx[i] - T.x[i], fy[i] - T.y[i]), 3) + ' m']);
    }
    var si = P.map.ofFrame[i];
    if (snaps.length) rows.push(['landmarks shown', si >= 0 ? String(snaps[si].x.length) + (P.map.mode === 'final' ? ' (final map)' : ' (map at ' + fmt(snaps[si].t, 1) + ' s)') : '0']);
    if (R) rows.push(['rays', String(R.off[i + 1] - R.off[i])]);
    nowT.innerHTML = '';
    rows.forEach(function (r) {
      var tr = document.createElement('tr');
      r.forEach(function (c) { var td = document.createElement('td'); td.textContent = c; tr.appendChild(td); });
      nowT.appendChild(tr);
    });
    tlabel.textContent = 't = ' + fmt(ft[i], 2) + ' s';
  }

  // ---------------------------------------------------------------- time plots
  var PLOTS = (P.plots || []).map(function (pl) {
    var k = pl.scale || 1, sc = function (a) { return a ? Float64Array.from(a, function (v) { return v === null ? NaN : v * k; }) : null; };
    return {name: pl.name, unit: pl.unit, y: sc(pl.y), band: sc(pl.band), lines: pl.lines ? pl.lines.map(function (v) { return v * k; }) : null,
      log: !!pl.log, canvas: null, base: null};
  });
  var plotsDiv = $('plots');
  if (!PLOTS.length) $('plotsec').style.display = 'none';
  PLOTS.forEach(function (pl) {
    var c = document.createElement('canvas'); c.className = 'plot'; c.title = pl.name + ' (click to seek)';
    plotsDiv.appendChild(c); pl.canvas = c;
    function seek(ev) {
      var r = c.getBoundingClientRect(), u = (ev.clientX - r.left - 34) / Math.max(r.width - 40, 1);
      pause(); setFrame(bisect(ft, t0 + Math.max(0, Math.min(1, u)) * dur));
    }
    c.addEventListener('pointerdown', function (ev) { seek(ev); c.setPointerCapture(ev.pointerId); });
    c.addEventListener('pointermove', function (ev) { if (ev.buttons) seek(ev); });
  });
  function tfm(pl, v) { return pl.log ? Math.log10(Math.max(v, 1e-3)) : v; }
  function sizePlots() {
    PLOTS.forEach(function (pl) {
      var r = pl.canvas.getBoundingClientRect(), w = Math.max(50, Math.round(r.width)), h = Math.max(40, Math.round(r.height));
      pl.w = w; pl.h = h; pl.canvas.width = Math.round(w * dpr); pl.canvas.height = Math.round(h * dpr);
      renderPlotBase(pl);
    });
    drawPlotCursors();
  }
  function renderPlotBase(pl) {
    var w = pl.w, h = pl.h, L = 34, Rm = 6, Tm = 13, B = 4;
    var lo = Infinity, hi = -Infinity;
    for (var i = 0; i < F; i++) {
      var v = pl.y[i];
      if (v === v) { v = tfm(pl, v); if (v < lo) lo = v; if (v > hi) hi = v; }
      if (pl.band && pl.band[i] === pl.band[i]) { if (pl.band[i] > hi) hi = pl.band[i]; if (-pl.band[i] < lo) lo = -pl.band[i]; }
    }
    (pl.lines || []).forEach(function (v) { v = tfm(pl, v); if (v < lo) lo = v; if (v > hi) hi = v; });
    if (!(lo <= hi)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-9) { hi += 0.5; lo -= 0.5; }
    var X = function (i) { return L + (dur > 0 ? (ft[i] - t0) / dur : i / Math.max(F - 1, 1)) * (w - L - Rm); };
    var Y = function (v) { return Tm + (hi - v) / (hi - lo) * (h - Tm - B); };
    pl.X = X;
    var off = document.createElement('canvas'); off.width = pl.canvas.width; off.height = pl.canvas.height;
    var g = off.getContext('2d'); g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.fillStyle = '#fff'; g.fillRect(0, 0, w, h);
    if (pl.band) {   // ±2σ band around zero
      g.fillStyle = 'rgba(31,102,180,0.15)'; g.beginPath();
      for (var a = 0; a < F; a++) { var bv = pl.band[a] === pl.band[a] ? pl.band[a] : 0; if (a) g.lineTo(X(a), Y(bv)); else g.moveTo(X(a), Y(bv)); }
      for (var b = F - 1; b >= 0; b--) { var bw = pl.band[b] === pl.band[b] ? pl.band[b] : 0; g.lineTo(X(b), Y(-bw)); }
      g.closePath(); g.fill();
    }
    g.strokeStyle = '#bbb'; g.lineWidth = 1;
    if (lo < 0 && hi > 0) { g.beginPath(); g.moveTo(L, Y(0)); g.lineTo(w - Rm, Y(0)); g.stroke(); }
    (pl.lines || []).forEach(function (v) {
      g.strokeStyle = '#999'; g.setLineDash([4, 3]); g.beginPath(); g.moveTo(L, Y(tfm(pl, v))); g.lineTo(w - Rm, Y(tfm(pl, v))); g.stroke(); g.setLineDash([]);
    });
    g.strokeStyle = '#1f66b4'; g.lineWidth = 1.2; g.beginPath();
    var pen = false;
    for (var k = 0; k < F; k++) {
      var yv = pl.y[k];
      if (yv !== yv) { pen = false; continue; }
      if (pen) g.lineTo(X(k), Y(tfm(pl, yv))); else { g.moveTo(X(k), Y(tfm(pl, yv))); pen = true; }
    }
    g.stroke();
    g.fillStyle = '#333'; g.font = '11px sans-serif';
    g.fillText(pl.name + (pl.unit && pl.unit !== 'count' ? ' [' + pl.unit + ']' : '') + (pl.band ? '  ±2σ shaded' : '') + (pl.log ? '  (log)' : ''), L, 10);
    g.fillStyle = '#666'; g.font = '10px sans-serif';
    var lab = function (v) { return pl.log ? Math.pow(10, v).toPrecision(2) : (Math.abs(v) >= 100 || pl.unit === 'count' ? v.toFixed(0) : v.toPrecision(2)); };
    g.fillText(lab(hi), 2, Tm + 8); g.fillText(lab(lo), 2, h - B);
    pl.base = off;
  }
  function drawPlotCursors() {
    PLOTS.forEach(function (pl) {
      if (!pl.base) return;
      var g = pl.canvas.getContext('2d');
      g.setTransform(1, 0, 0, 1, 0, 0); g.drawImage(pl.base, 0, 0);
      g.setTransform(dpr, 0, 0, dpr, 0, 0);
      var x = pl.X(frame);
      g.strokeStyle = '#d62728'; g.lineWidth = 1.5; g.beginPath(); g.moveTo(x, 12); g.lineTo(x, pl.h); g.stroke();
      var v = pl.y[frame];
      g.fillStyle = '#d62728'; g.font = '10px sans-serif';
      var txt = v === v ? (Math.abs(v) >= 100 || pl.unit === 'count' ? v.toFixed(0) : v.toPrecision(3)) : '—';
      g.fillText(txt, Math.max(pl.w - 50, 40), 10);
    });
  }

  // ---------------------------------------------------------------- interaction
  function play() {
    if (playing) return;
    if (frame >= F - 1) setFrame(0);
    playing = true; simT = ft[frame]; lastTs = null; playBtn.textContent = '❚❚ pause';
    requestAnimationFrame(tick);
  }
  function pause() { playing = false; playBtn.textContent = '▶ play'; }
  function tick(ts) {
    if (!playing) return;
    if (lastTs !== null) {
      var dt = Math.min((ts - lastTs) / 1000, 0.25), sp = +speedSel.value;
      if (dur > 0) simT += dt * sp; else simT = t0;
      var i = dur > 0 ? bisect(ft, simT) : Math.min(frame + 1, F - 1);
      if (i !== frame) setFrame(i);
      if (frame >= F - 1) { pause(); return; }
    }
    lastTs = ts;
    requestAnimationFrame(tick);
  }
  playBtn.addEventListener('click', function () { if (playing) pause(); else play(); });
  slider.addEventListener('input', function () { setFrame(+slider.value); });
  $('fit').addEventListener('click', fit);
  document.addEventListener('keydown', function (ev) {
    var tag = (ev.target && ev.target.tagName) || '';
    if (ev.key === ' ' && tag !== 'BUTTON' && tag !== 'SELECT') { ev.preventDefault(); if (playing) pause(); else play(); }
    else if (tag !== 'INPUT' && tag !== 'SELECT' && (ev.key === 'ArrowRight' || ev.key === 'ArrowLeft')) {
      pause(); setFrame(frame + (ev.key === 'ArrowRight' ? 1 : -1) * (ev.shiftKey ? 10 : 1));
    }
  });
  function zoomAt(f, px, py) {
    view.ox = px - (px - view.ox) * f; view.oy = py - (py - view.oy) * f; view.s *= f; requestDraw();
  }
  canvas.addEventListener('wheel', function (ev) {
    ev.preventDefault();
    var r = canvas.getBoundingClientRect();
    zoomAt(Math.exp(-ev.deltaY * (ev.deltaMode === 1 ? 0.05 : 0.0015)), ev.clientX - r.left, ev.clientY - r.top);
  }, {passive: false});
  var drag = null;
  canvas.addEventListener('pointerdown', function (ev) {
    drag = {x: ev.clientX, y: ev.clientY, ox: view.ox, oy: view.oy};
    canvas.setPointerCapture(ev.pointerId); canvas.classList.add('dragging');
  });
  canvas.addEventListener('pointermove', function (ev) {
    if (!drag) return;
    view.ox = drag.ox + ev.clientX - drag.x; view.oy = drag.oy + ev.clientY - drag.y; requestDraw();
  });
  function endDrag() { drag = null; canvas.classList.remove('dragging'); }
  canvas.addEventListener('pointerup', endDrag);
  canvas.addEventListener('pointercancel', endDrag);
  canvas.addEventListener('dblclick', fit);
  window.addEventListener('resize', resize);

  // ---------------------------------------------------------------- test API
  window.slamnavViewer = {
    nFrames: F,
    setFrame: setFrame,
    getFrame: function () { return frame; },
    play: play,
    pause: pause,
    fit: fit,
    zoom: function (f) { zoomAt(f, W / 2, H / 2); draw(); },
    layers: function () { return LAYERS.map(function (L) { return L.key; }); },
    setLayer: function (key, v) {
      if (!(key in on)) throw new Error('no layer ' + key);
      on[key] = !!v; var cb = $('layer-' + key); if (cb) cb.checked = !!v; draw();
    },
    state: function () {
      var rs = drawn.robot ? {x: sx(drawn.robot.x), y: sy(drawn.robot.y)} : null;
      return {frame: frame, t: ft[frame], playing: playing, robot: drawn.robot, truthRobot: drawn.truthRobot,
        robotScreen: rs, drawn: JSON.parse(JSON.stringify(drawn)), layers: JSON.parse(JSON.stringify(on)),
        view: {s: view.s, ox: view.ox, oy: view.oy}};
    }
  };
  resize();
  setFrame(0);
  document.body.dataset.ready = '1';
})();
