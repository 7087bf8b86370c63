// sms-sim view: the page's own code. Reads the JSON block #sms-data (written by
// plant-sim/src/output/page/mod.rs), builds the robot from its shapes, places every link and
// tool at the poses computed by the controller's forward kinematics (no kinematics here), and
// draws the charts with uPlot. window.smsView is the contract with the tests.
(function () {
  'use strict';
  const api = (window.smsView = { ready: false, readyMs: null, errors: [], webgl: false });
  window.addEventListener('error', (e) => api.errors.push(String(e.message || e)));
  document.addEventListener('securitypolicyviolation', (e) =>
    api.errors.push('refused by the page policy: ' + e.violatedDirective + ' ' + e.blockedURI));

  const parseStart = performance.now();
  const data = JSON.parse(document.getElementById('sms-data').textContent);
  const parseMs = performance.now() - parseStart;
  const POSE = 7;
  const $ = (id) => document.getElementById(id);
  const PALETTE = ['#1f77b4', '#d62728', '#2ca02c', '#ff7f0e', '#9467bd', '#8c564b', '#e377c2',
    '#7f7f7f', '#bcbd22', '#17becf'];
  const TRACK_TINTS = [null, '#e8eefc', '#ffd27a', '#b8f0c8', '#f5b8d0', '#c8c8ff'];

  function decode(b64) {
    const s = atob(b64);
    const bytes = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) bytes[i] = s.charCodeAt(i);
    return new Float64Array(bytes.buffer);
  }

  const state = { time: 0, tEnd: 0, playing: false, speed: 1, camera: 'follow', lastBase: null };
  let three = null; // { renderer, scene, camera, controls }
  const tracks = [];
  let target = null;
  const charts = [];

  // ---- scene -------------------------------------------------------------------------------
  function geometryOf(g) {
    if (g.box) return new THREE.BoxGeometry(g.box[0], g.box[1], g.box[2]);
    if (g.cylinder) {
      const c = new THREE.CylinderGeometry(g.cylinder[0], g.cylinder[0], g.cylinder[1], 28);
      c.rotateX(Math.PI / 2); // three's cylinder axis is y, the URDF's is z
      return c;
    }
    return new THREE.SphereGeometry(g.sphere, 24, 16);
  }

  function materialOf(rgba, style) {
    const color = new THREE.Color().setRGB(rgba[0], rgba[1], rgba[2], THREE.SRGBColorSpace);
    if (style.tint) color.lerp(new THREE.Color(style.tint), 0.55);
    const m = new THREE.MeshStandardMaterial({ color, roughness: 0.55, metalness: 0.15 });
    if (style.opacity < 1) {
      m.transparent = true;
      m.opacity = style.opacity;
      m.depthWrite = false;
    }
    if (style.wireframe) m.wireframe = true;
    return m;
  }

  // One robot: a group per body (link) and per tool frame, all children of one root at the
  // world origin, so a body's matrixWorld is exactly the pose it was given.
  function buildRobot(model, style) {
    const root = new THREE.Group();
    const bodies = model.bodies.map(() => new THREE.Group());
    const tools = model.tools.map(() => new THREE.Group());
    const world = new THREE.Group();
    for (const g of [...bodies, ...tools, world]) root.add(g);
    for (const s of model.shapes) {
      const holder = new THREE.Group();
      holder.position.set(s.p[0], s.p[1], s.p[2]);
      holder.quaternion.set(s.q[0], s.q[1], s.q[2], s.q[3]);
      holder.add(new THREE.Mesh(geometryOf(s.geometry), materialOf(s.rgba, style)));
      (s.body === null ? world : bodies[s.body]).add(holder);
    }
    three.scene.add(root);
    return { root, bodies, tools };
  }

  function setPose(obj, p, o) {
    obj.position.set(p[o], p[o + 1], p[o + 2]);
    obj.quaternion.set(p[o + 3], p[o + 4], p[o + 5], p[o + 6]);
  }

  const tmpA = { v: null, q: null };
  function lerpPose(obj, p, o0, o1, a) {
    tmpA.v.set(p[o1], p[o1 + 1], p[o1 + 2]);
    obj.position.set(p[o0], p[o0 + 1], p[o0 + 2]).lerp(tmpA.v, a);
    tmpA.q.set(p[o1 + 3], p[o1 + 4], p[o1 + 5], p[o1 + 6]);
    obj.quaternion.set(p[o0 + 3], p[o0 + 4], p[o0 + 5], p[o0 + 6]).slerp(tmpA.q, a);
  }

  function objectsOf(robot) {
    return [...robot.bodies, ...robot.tools];
  }

  // Show track `tr` at `time`: the frame at or before it, interpolated towards the next one
  // (exactly a frame's poses when `time` is that frame's time).
  function place(tr, time) {
    const t = tr.t;
    let lo = 0, hi = t.length - 1;
    if (time <= t[0]) hi = 0;
    else if (time >= t[hi]) lo = hi;
    else {
      while (hi - lo > 1) {
        const mid = (lo + hi) >> 1;
        if (t[mid] <= time) lo = mid; else hi = mid;
      }
    }
    const k = lo;
    const objs = objectsOf(tr.robot);
    const stride = objs.length * POSE;
    if (k + 1 < t.length && time > t[k]) {
      const a = (time - t[k]) / (t[k + 1] - t[k]);
      objs.forEach((o, i) => lerpPose(o, tr.poses, k * stride + i * POSE, (k + 1) * stride + i * POSE, a));
    } else {
      objs.forEach((o, i) => setPose(o, tr.poses, k * stride + i * POSE));
    }
    tr.frame = k;
    for (const trail of tr.trails) trail.geometry.setDrawRange(0, k + 1);
  }

  function toolColour(model, j, trackIndex) {
    if (trackIndex > 0) return TRACK_TINTS[trackIndex % TRACK_TINTS.length];
    const s = model.shapes.find((x) => x.name.startsWith(model.tools[j] + '/'));
    const c = s ? s.rgba : [1, 1, 1, 1];
    return new THREE.Color().setRGB(c[0], c[1], c[2], THREE.SRGBColorSpace);
  }

  function buildTrails(model, tr, index) {
    const nb = model.bodies.length, nt = model.tools.length, frames = tr.t.length;
    return model.tools.map((_, j) => {
      const pts = new Float32Array(frames * 3);
      for (let k = 0; k < frames; k++) {
        const o = (k * (nb + nt) + nb + j) * POSE;
        pts.set([tr.poses[o], tr.poses[o + 1], tr.poses[o + 2]], k * 3);
      }
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(pts, 3));
      const colour = toolColour(model, j, index);
      const mat = index === 0
        ? new THREE.LineBasicMaterial({ color: colour })
        : new THREE.LineDashedMaterial({ color: colour, dashSize: 0.03, gapSize: 0.02 });
      const line = new THREE.Line(g, mat);
      if (index > 0) line.computeLineDistances();
      three.scene.add(line);
      return line;
    });
  }

  function buildScene() {
    const canvas = $('scene');
    const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.outputColorSpace = THREE.SRGBColorSpace;
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0x0b0f1a);
    const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 500);
    camera.up.set(0, 0, 1);
    const controls = new THREE.OrbitControls(camera, canvas);
    controls.enableDamping = false;
    controls.addEventListener('change', () => requestFrame());
    three = { renderer, scene, camera, controls };
    api.webgl = true;
    api.timings.renderer = Math.round(performance.now());
    tmpA.v = new THREE.Vector3();
    tmpA.q = new THREE.Quaternion();

    scene.add(new THREE.AmbientLight(0xffffff, 0.55));
    const sun = new THREE.DirectionalLight(0xffffff, 2.2);
    sun.position.set(4, -6, 8);
    scene.add(sun);
    const fill = new THREE.DirectionalLight(0xbfd4ff, 0.7);
    fill.position.set(-5, 4, -3);
    scene.add(fill);
    const axes = new THREE.AxesHelper(0.5); // N at the origin: x red, y green, z blue
    scene.add(axes);
    const grid = new THREE.GridHelper(10, 20, 0x3a4560, 0x222a3c);
    grid.rotation.x = Math.PI / 2; // the x-y plane of N (z up)
    grid.position.z = -1.5;
    scene.add(grid);

    const model = data.scene;
    data.tracks.forEach((src, i) => {
      const style = i === 0 ? { opacity: 1 } : { opacity: 0.45, tint: TRACK_TINTS[i % TRACK_TINTS.length] };
      const tr = { label: src.label, t: src.t, rows: src.rows, poses: decode(src.poses), frame: 0 };
      tr.robot = buildRobot(model, style);
      tr.trails = buildTrails(model, tr, i);
      tracks.push(tr);
      state.tEnd = Math.max(state.tEnd, tr.t[tr.t.length - 1]);
    });
    api.timings.robots = Math.round(performance.now());
    if (data.target) {
      const robot = buildRobot(model, { opacity: 0.22, tint: '#7fe3ff' });
      target = { label: data.target.label, t: [0], rows: [0], poses: decode(data.target.poses), robot, trails: [] };
      place(target, 0);
    }
    resize();
    placeAll(0);
    aimCamera();
  }

  function basePosition(tr) {
    return tr.robot.bodies[data.scene.base_body].position.clone();
  }

  // Start: looking at the base from the front-right, above, far enough to see the whole path.
  function aimCamera() {
    const c = three.camera, tr = tracks[0];
    const start = basePosition(tr);
    const end = target ? target.robot.bodies[data.scene.base_body].position.clone() : start.clone();
    const centre = start.clone().add(end).multiplyScalar(0.5);
    const span = Math.max(5, start.distanceTo(end) * 2.5);
    c.position.copy(centre).add(new THREE.Vector3(0.75 * span, -0.9 * span, 0.55 * span));
    three.controls.target.copy(centre);
    c.lookAt(centre);
    state.lastBase = start;
    state.centre = centre;
  }

  function placeAll(time) {
    for (const tr of tracks) place(tr, time);
    if (state.camera === 'follow' && tracks.length) {
      const b = basePosition(tracks[0]);
      if (state.lastBase) {
        const d = b.clone().sub(state.lastBase);
        three.camera.position.add(d);
        three.controls.target.add(d);
      }
      state.lastBase = b;
    } else if (tracks.length) {
      state.lastBase = basePosition(tracks[0]);
    }
  }

  function resize() {
    const canvas = $('scene');
    const w = canvas.clientWidth || 640, h = canvas.clientHeight || 480;
    three.renderer.setSize(w, h, false);
    three.camera.aspect = w / h;
    three.camera.updateProjectionMatrix();
  }

  function render() {
    if (!three) return;
    three.renderer.render(three.scene, three.camera);
  }

  function hud() {
    const lines = [];
    for (const tr of tracks) {
      const b = basePosition(tr);
      lines.push(`${tr.label}: row ${tr.rows[tr.frame] + 1}, base (${b.x.toFixed(3)}, ${b.y.toFixed(3)}, ${b.z.toFixed(3)}) m`);
    }
    $('hud').textContent = lines.join('\n');
  }

  // ---- time ---------------------------------------------------------------------------------
  // Drawing is on demand (a new time, a camera move, a resize) and every animation frame
  // while playing: a still page costs no CPU (SwiftShader draws on the CPU). Chart cursors
  // follow at most ten times a second while playing.
  let frameRequested = false, chartsDirty = false, lastWall = null, lastChartRedraw = 0;
  function requestFrame() {
    if (!frameRequested) {
      frameRequested = true;
      requestAnimationFrame(frame);
    }
  }

  function setTime(t) {
    state.time = Math.min(Math.max(t, 0), state.tEnd);
    if (three) {
      placeAll(state.time);
      hud();
    }
    $('time').value = String(state.time);
    $('clock').textContent = `t = ${state.time.toFixed(3)} s`;
    chartsDirty = true;
    requestFrame();
  }

  function frame(now) {
    frameRequested = false;
    if (state.playing) {
      if (lastWall !== null) {
        let t = state.time + ((now - lastWall) / 1000) * state.speed;
        if (t >= state.tEnd) { t = state.tEnd; togglePlay(false); }
        setTime(t);
      }
      lastWall = now;
      requestFrame();
    }
    if (chartsDirty && (!state.playing || now - lastChartRedraw > 100)) {
      for (const c of charts) if (c.time) c.u.redraw(false, false);
      chartsDirty = false;
      lastChartRedraw = now;
    }
    render();
  }

  function togglePlay(on) {
    state.playing = on === undefined ? !state.playing : on;
    if (state.playing && state.time >= state.tEnd) setTime(0);
    lastWall = null;
    $('play').innerHTML = state.playing ? '&#10074;&#10074;' : '&#9654;';
    requestFrame();
  }

  function wireControls() {
    $('play').addEventListener('click', () => togglePlay());
    document.addEventListener('keydown', (e) => {
      if (e.code === 'Space' && e.target.tagName !== 'INPUT' && e.target.tagName !== 'SELECT') {
        e.preventDefault();
        togglePlay();
      }
    });
    const slider = $('time');
    slider.max = String(state.tEnd);
    slider.addEventListener('input', () => setTime(parseFloat(slider.value)));
    $('speed').addEventListener('change', (e) => { state.speed = parseFloat(e.target.value); });
    $('camera').addEventListener('change', (e) => {
      state.camera = e.target.value;
      if (state.camera === 'fixed') {
        aimCamera();
        setTime(state.time);
      }
    });
    $('show-target').addEventListener('change', (e) => { if (target) target.robot.root.visible = e.target.checked; });
    $('show-trails').addEventListener('change', (e) => {
      for (const tr of tracks) for (const l of tr.trails) l.visible = e.target.checked;
    });
    if (!target) $('show-target').parentElement.style.display = 'none';
    const toggles = $('track-toggles');
    if (tracks.length > 1) {
      tracks.forEach((tr, i) => {
        const label = document.createElement('label');
        const box = document.createElement('input');
        box.type = 'checkbox';
        box.checked = true;
        box.addEventListener('change', () => {
          tr.robot.root.visible = box.checked;
          for (const l of tr.trails) l.visible = box.checked && $('show-trails').checked;
        });
        label.append(box, ' ' + tr.label);
        toggles.append(label, ' ');
      });
    }
    const legend = [];
    tracks.forEach((tr, i) => legend.push(
      `<span><i style="background:${i === 0 ? '#d9b04a' : TRACK_TINTS[i % TRACK_TINTS.length]}"></i>${esc(tr.label)}${i === 0 ? '' : ' (translucent)'}</span>`));
    if (target) legend.push(`<span><i style="background:#7fe3ff"></i>${esc(target.label)} (ghost)</span>`);
    legend.push('<span>trails: tool paths; axes: N at its origin (x red, y green, z blue); grid 0.5 m at z = -1.5 m</span>');
    $('legend').innerHTML = legend.join('');
    window.addEventListener('resize', () => {
      if (three) resize();
      requestFrame();
      for (const c of charts) c.u.setSize({ width: chartWidth(c.el), height: c.u.height });
    });
  }

  function esc(s) {
    return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
  }

  // ---- panel --------------------------------------------------------------------------------
  function chartWidth(el) {
    return Math.max(320, el.clientWidth || $('panel').clientWidth - 40);
  }

  function seriesColour(chart, i) {
    const s = chart.series[i];
    if (s.color) return s.color;
    const labels = [...new Set(chart.series.map((x) => x.label))];
    return PALETTE[labels.indexOf(s.label) % PALETTE.length];
  }

  function runLabel(run) {
    return tracks[run] ? tracks[run].label : data.tracks[run] ? data.tracks[run].label : 'run ' + (run + 1);
  }

  function makeChart(parent, c) {
    const el = document.createElement('div');
    el.className = 'chart';
    parent.append(el);
    const multiRun = c.series.some((s) => s.run > 0);
    const series = [{ label: c.x_label }];
    c.series.forEach((s, i) => {
      const colour = seriesColour(c, i);
      const sp = { label: multiRun ? `${s.label} (${runLabel(s.run)})` : s.label, stroke: colour, width: 1.4, spanGaps: true };
      if (s.run > 0) sp.dash = [6, 4];
      if (c.style === 'step') sp.paths = uPlot.paths.stepped({ align: 1 });
      if (c.style === 'bars') {
        sp.paths = uPlot.paths.bars({ size: [0.9, 60] });
        sp.fill = colour + '99';
        sp.points = { show: false };
      }
      series.push(sp);
    });
    const yAxis = { label: c.y_label, size: 70 };
    const yScale = {};
    if (c.log_y) yScale.distr = 3;
    if (c.categories.length) {
      yScale.range = [-0.5, c.categories.length - 0.5];
      yAxis.splits = () => c.categories.map((_, i) => i);
      yAxis.values = (u, vals) => vals.map((v) => c.categories[v] || '');
      yAxis.size = 110;
    }
    const hooks = {};
    if (c.time_axis) {
      hooks.draw = [(u) => {
        const x = u.valToPos(state.time, 'x', true);
        const ctx = u.ctx;
        ctx.save();
        ctx.strokeStyle = '#e0452b';
        ctx.lineWidth = 1.5;
        ctx.beginPath();
        ctx.moveTo(x, u.bbox.top);
        ctx.lineTo(x, u.bbox.top + u.bbox.height);
        ctx.stroke();
        ctx.restore();
      }];
    }
    const opts = {
      title: c.title,
      width: chartWidth(el),
      height: c.categories.length ? 170 : 230,
      series,
      scales: { x: { time: false }, y: yScale },
      axes: [{ label: c.x_label }, yAxis],
      cursor: { drag: { x: true, y: false } },
      hooks,
    };
    const u = new uPlot(opts, [c.x, ...c.series.map((s) => s.values)], el);
    if (c.time_axis && three) {
      u.over.addEventListener('click', () => {
        if (u.cursor.left >= 0) setTime(u.posToVal(u.cursor.left, 'x'));
      });
    }
    charts.push({ u, el, time: c.time_axis });
  }

  function buildPanel() {
    const panel = $('panel');
    for (const s of data.sections) {
      const box = document.createElement('div');
      box.className = 'section';
      panel.append(box);
      if (s.kind === 'html') {
        if (s.title) {
          const h = document.createElement('h2');
          h.textContent = s.title;
          box.append(h);
        }
        const body = document.createElement('div');
        body.innerHTML = s.html;
        box.append(body);
      } else if (s.kind === 'chart') {
        makeChart(box, s);
      }
    }
    // Buttons that replay a run in the viewer (a campaign's worst runs): data-track="i".
    panel.querySelectorAll('button[data-track]').forEach((b) => b.addEventListener('click', () => {
      const i = parseInt(b.dataset.track, 10);
      tracks.forEach((tr, k) => { tr.robot.root.visible = k === i; for (const l of tr.trails) l.visible = k === i; });
      setTime(0);
      togglePlay(true);
    }));
  }

  // ---- the tests' interface -----------------------------------------------------------------
  function matrixOf(obj) {
    return Array.from(obj.matrixWorld.elements);
  }
  api.tracks = () => tracks.map((tr) => ({ label: tr.label, t: tr.t, rows: tr.rows }));
  api.seekFrame = (i, k) => {
    setTime(tracks[i].t[k]);
    render();
    return { time: state.time, frame: tracks[i].frame };
  };
  // Each body's and tool's matrixWorld (column-major 4x4) as the page draws it.
  api.poses = (i) => {
    const tr = i === 'target' ? target : tracks[i];
    three.scene.updateMatrixWorld(true);
    return { frame: tr.frame, bodies: tr.robot.bodies.map(matrixOf), tools: tr.robot.tools.map(matrixOf) };
  };
  api.setCamera = (eye, at, fovDeg) => {
    state.camera = 'fixed';
    $('camera').value = 'fixed';
    const c = three.camera;
    c.fov = fovDeg;
    c.position.set(eye[0], eye[1], eye[2]);
    three.controls.target.set(at[0], at[1], at[2]);
    c.lookAt(three.controls.target);
    c.updateProjectionMatrix();
    render();
    return api.viewport();
  };
  api.viewport = () => {
    const r = $('scene').getBoundingClientRect();
    return { left: r.left, top: r.top, width: r.width, height: r.height, dpr: window.devicePixelRatio || 1, aspect: three ? three.camera.aspect : null };
  };
  api.showOnly = (i) => tracks.forEach((tr, k) => { tr.robot.root.visible = k === i; });

  // ---- start --------------------------------------------------------------------------------
  function start() {
    const mark = (name) => { api.timings[name] = Math.round(performance.now()); };
    api.timings = {};
    mark('script');
    api.timings.parse_ms = Math.round(parseMs);
    $('title').textContent = data.title;
    $('subtitle').textContent = data.subtitle;
    if (data.scene && data.tracks.length) {
      try {
        buildScene();
      } catch (e) {
        api.errors.push('3D view: ' + e.message);
        document.body.classList.add('no-scene');
        three = null;
      }
    } else {
      document.body.classList.add('no-scene');
    }
    mark('scene');
    wireControls();
    buildPanel();
    mark('panel');
    // A moment to open at: index.html#t=3.5 (and &camera=fixed).
    const hash = new URLSearchParams(location.hash.slice(1));
    if (hash.get('camera') === 'fixed') {
      $('camera').value = 'fixed';
      $('camera').dispatchEvent(new Event('change'));
    }
    setTime(parseFloat(hash.get('t')) || 0);
    render();
    mark('first_frame');
    api.ready = true;
    api.readyMs = performance.now();
    document.body.dataset.state = 'ready';
    document.body.dataset.timings = JSON.stringify(api.timings);
    $('status').textContent = api.errors.length ? 'ready, with errors: ' + api.errors.join('; ') : 'ready';
  }
  start();
})();
