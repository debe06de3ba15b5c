// falloff's rig page: a small WebGL viewer with no dependencies (MIT, part of falloff).
// Reads the JSON block #falloff-data written by falloff.engine.html and draws the mesh with the
// editor's displays; the pose sliders deform it by linear blend skinning with the exported weights.
(function () {
  "use strict";

  const DATA = JSON.parse(document.getElementById("falloff-data").textContent);

  // ------------------------------------------------------------------ data
  function decode(b64, Type) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  }
  const N = DATA.n_vertices;
  const REST = decode(DATA.positions, Float32Array);
  const FACES = decode(DATA.faces, Uint32Array);
  const COLORS = DATA.colors;
  const RC = DATA.region_codes;
  const DEF = DATA.deformers.map(function (d) {
    return {
      name: d.name,
      color: hexRgb(d.color),
      hex: d.color,
      visible: !d.hidden,
      locked: d.locked,
      control: d.control,
      joint: d.joint,
      regions: decode(d.regions, Uint8Array),
      dFocal: decode(d.d_focal, Float32Array),
      dFalloff: decode(d.d_falloff, Float32Array),
      weights: decode(d.weights, Float32Array),
      blended: decode(d.blended, Float32Array),
      pose: [0, 0, 0, 0, 0, 0], // move x, y, z; rotate x, y, z (degrees)
      sliders: [],
    };
  });
  const state = { display: "blend", gradations: true, active: DEF.length ? 0 : -1 };
  const current = new Float32Array(REST); // the deformed positions
  const normals = new Float32Array(REST.length);
  const colors = new Float32Array(REST.length);

  function hexRgb(h) {
    const s = h.replace("#", "");
    return [0, 2, 4].map(function (i) { return parseInt(s.substr(i, 2), 16) / 255; });
  }
  function fmt(v, digits) {
    return Number.isFinite(v) ? v.toFixed(digits) : "—";
  }

  // bounding sphere of the rest mesh: the camera frames it
  let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < N; i++) {
    for (let a = 0; a < 3; a++) {
      const v = REST[3 * i + a];
      if (v < lo[a]) lo[a] = v;
      if (v > hi[a]) hi[a] = v;
    }
  }
  const CENTER = [0, 1, 2].map(function (a) { return (lo[a] + hi[a]) / 2; });
  const RADIUS = Math.max(1e-9, 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));

  // ------------------------------------------------------------------ colours (as falloff.widget.colors)
  function colorRegions() {
    const d = DEF[state.active];
    const table = {};
    table[RC.unaffected] = COLORS.unaffected;
    table[RC.falloff] = COLORS.falloff;
    table[RC.focal] = COLORS.focal;
    table[RC.focal_inferred] = COLORS.focal_inferred;
    table[RC.unaffected_inferred] = COLORS.unaffected_inferred;
    for (let i = 0; i < N; i++) {
      const c = d ? table[d.regions[i]] : COLORS.unaffected;
      colors.set(c, 3 * i);
    }
  }
  function colorWeights() {
    const d = DEF[state.active];
    const L = COLORS.light, D = COLORS.dark;
    for (let i = 0; i < N; i++) {
      const w = d ? Math.min(1, Math.max(0, d.weights[i] || 0)) : 0;
      for (let a = 0; a < 3; a++) colors[3 * i + a] = (1 - w) * L[a] + w * D[a];
    }
  }
  function colorBlend() {
    const base = COLORS.unaffected;
    const shown = DEF.filter(function (d) { return d.visible; });
    for (let i = 0; i < N; i++) {
      let total = 0, r = 0, g = 0, b = 0;
      for (const d of shown) {
        let w = Math.min(1, Math.max(0, d.weights[i] || 0));
        if (!state.gradations) w = w > 1e-3 ? 1 : 0;
        total += w; r += w * d.color[0]; g += w * d.color[1]; b += w * d.color[2];
      }
      let out;
      if (total <= 0) out = base;
      else if (!state.gradations) out = [r / total, g / total, b / total];
      else {
        const amount = Math.min(1, total);
        out = [0, 1, 2].map(function (a) { return (1 - amount) * base[a] + amount * [r, g, b][a] / total; });
      }
      colors.set(out, 3 * i);
    }
  }
  function recolor() {
    if (state.display === "regions") colorRegions();
    else if (state.display === "weights") colorWeights();
    else colorBlend();
    upload("color", colors);
    legend();
    render();
  }

  // ------------------------------------------------------------------ pose: linear blend skinning
  function rot(axis, deg) {
    const t = deg * Math.PI / 180, c = Math.cos(t), s = Math.sin(t);
    if (axis === 0) return [1, 0, 0, 0, c, -s, 0, s, c];
    if (axis === 1) return [c, 0, s, 0, 1, 0, -s, 0, c];
    return [c, -s, 0, s, c, 0, 0, 0, 1];
  }
  function mul3(a, b) {
    const o = new Array(9);
    for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) {
      o[3 * r + c] = a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] + a[3 * r + 2] * b[6 + c];
    }
    return o;
  }
  // The posed local transform about the pivot: T(move) Rz Ry Rx REST, as falloff.widget.tools.pose_control.
  function posed(d) {
    const m = d.joint.matrix; // row-major 4x4
    let A = [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]];
    let t = [m[3], m[7], m[11]];
    for (const axis of [0, 1, 2]) {
      const deg = d.pose[3 + axis];
      if (deg) {
        const R = rot(axis, deg);
        A = mul3(R, A);
        t = [0, 1, 2].map(function (r) { return R[3 * r] * t[0] + R[3 * r + 1] * t[1] + R[3 * r + 2] * t[2]; });
      }
    }
    t = [t[0] + d.pose[0], t[1] + d.pose[1], t[2] + d.pose[2]];
    return { A: A, t: t };
  }
  function isIdentity(A, t) {
    const I = [1, 0, 0, 0, 1, 0, 0, 0, 1];
    return A.every(function (v, k) { return v === I[k]; }) && t.every(function (v) { return v === 0; });
  }
  function deform() {
    current.set(REST);
    for (const d of DEF) {
      if (!d.joint) continue;
      const P = posed(d), A = P.A, t = P.t, p0 = d.joint.pivot;
      if (isIdentity(A, t)) continue;
      const w = d.blended;
      for (let i = 0; i < N; i++) {
        const wi = w[i];
        if (!wi) continue;
        const x = REST[3 * i] - p0[0], y = REST[3 * i + 1] - p0[1], z = REST[3 * i + 2] - p0[2];
        for (let r = 0; r < 3; r++) {
          const moved = p0[r] + A[3 * r] * x + A[3 * r + 1] * y + A[3 * r + 2] * z + t[r];
          current[3 * i + r] += wi * (moved - REST[3 * i + r]);
        }
      }
    }
    computeNormals();
    upload("position", current);
    upload("normal", normals);
    render();
  }
  function computeNormals() {
    normals.fill(0);
    const P = current;
    for (let f = 0; f < FACES.length; f += 3) {
      const a = 3 * FACES[f], b = 3 * FACES[f + 1], c = 3 * FACES[f + 2];
      const ux = P[b] - P[a], uy = P[b + 1] - P[a + 1], uz = P[b + 2] - P[a + 2];
      const vx = P[c] - P[a], vy = P[c + 1] - P[a + 1], vz = P[c + 2] - P[a + 2];
      const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx; // area-weighted
      for (const k of [a, b, c]) { normals[k] += nx; normals[k + 1] += ny; normals[k + 2] += nz; }
    }
    for (let i = 0; i < normals.length; i += 3) {
      const l = Math.hypot(normals[i], normals[i + 1], normals[i + 2]) || 1;
      normals[i] /= l; normals[i + 1] /= l; normals[i + 2] /= l;
    }
  }

  // ------------------------------------------------------------------ WebGL
  const canvas = document.getElementById("canvas");
  const opts = { antialias: true, preserveDrawingBuffer: true };
  let gl = canvas.getContext("webgl2", opts);
  const webgl2 = !!gl;
  if (!gl) gl = canvas.getContext("webgl", opts);
  if (!gl || (!webgl2 && N > 65535 && !gl.getExtension("OES_element_index_uint"))) {
    document.getElementById("webgl-error").hidden = false;
    canvas.hidden = true;
    gl = null;
  }
  const VS = "attribute vec3 position; attribute vec3 normal; attribute vec3 color;\n" +
    "uniform mat4 view; uniform mat4 proj; varying vec3 vColor; varying vec3 vNormal;\n" +
    "void main() { vColor = color; vNormal = mat3(view) * normal; gl_Position = proj * view * vec4(position, 1.0); }";
  const FS = "precision mediump float; varying vec3 vColor; varying vec3 vNormal;\n" +
    "void main() { float l = abs(normalize(vNormal).z);\n" + // a headlight, both sides lit (open sheets)
    "  gl_FragColor = vec4(vColor * (0.35 + 0.65 * l), 1.0); }";
  const buffers = {};
  let program = null;
  if (gl) {
    const sh = function (type, src) {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    program = gl.createProgram();
    gl.attachShader(program, sh(gl.VERTEX_SHADER, VS));
    gl.attachShader(program, sh(gl.FRAGMENT_SHADER, FS));
    gl.linkProgram(program);
    gl.useProgram(program);
    for (const name of ["position", "normal", "color"]) {
      buffers[name] = { buf: gl.createBuffer(), loc: gl.getAttribLocation(program, name) };
      gl.enableVertexAttribArray(buffers[name].loc);
    }
    buffers.index = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, buffers.index);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, FACES, gl.STATIC_DRAW);
    gl.enable(gl.DEPTH_TEST);
  }
  function upload(name, array) {
    if (!gl) return;
    const b = buffers[name];
    gl.bindBuffer(gl.ARRAY_BUFFER, b.buf);
    gl.bufferData(gl.ARRAY_BUFFER, array, gl.DYNAMIC_DRAW);
    gl.vertexAttribPointer(b.loc, 3, gl.FLOAT, false, 0, 0);
  }

  // ------------------------------------------------------------------ camera: orbit and zoom
  const FOV = 35 * Math.PI / 180;
  const cam = {};
  function frame() {
    cam.target = CENTER.slice();
    cam.yaw = 25 * Math.PI / 180;
    cam.pitch = 20 * Math.PI / 180;
    cam.dist = 1.08 * RADIUS / Math.sin(FOV / 2);
  }
  frame();
  function eye() {
    const cp = Math.cos(cam.pitch);
    return [
      cam.target[0] + cam.dist * cp * Math.sin(cam.yaw),
      cam.target[1] + cam.dist * Math.sin(cam.pitch),
      cam.target[2] + cam.dist * cp * Math.cos(cam.yaw),
    ];
  }
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function unit(a) { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }
  function basis() {
    const e = eye(), f = unit(sub(cam.target, e));
    const r = unit(cross(f, [0, 1, 0])), u = cross(r, f);
    return { e: e, f: f, r: r, u: u };
  }
  function matrices() {
    const B = basis(), e = B.e, f = B.f, r = B.r, u = B.u;
    const view = [r[0], u[0], -f[0], 0, r[1], u[1], -f[1], 0, r[2], u[2], -f[2], 0,
      -dot(r, e), -dot(u, e), dot(f, e), 1]; // column-major
    const aspect = canvas.width / Math.max(1, canvas.height);
    const near = Math.max(cam.dist - 2 * RADIUS, cam.dist * 0.01), far = cam.dist + 2 * RADIUS;
    const k = 1 / Math.tan(FOV / 2);
    const proj = [k / aspect, 0, 0, 0, 0, k, 0, 0, 0, 0, (far + near) / (near - far), -1,
      0, 0, 2 * far * near / (near - far), 0];
    return { view: view, proj: proj };
  }
  let pending = false;
  function render() {
    if (!gl || pending) return;
    pending = true;
    requestAnimationFrame(draw);
  }
  function draw() {
    pending = false;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.round(canvas.clientWidth * dpr), h = Math.round(canvas.clientHeight * dpr);
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    const M = matrices();
    gl.uniformMatrix4fv(gl.getUniformLocation(program, "view"), false, new Float32Array(M.view));
    gl.uniformMatrix4fv(gl.getUniformLocation(program, "proj"), false, new Float32Array(M.proj));
    for (const name of ["position", "normal", "color"]) {
      gl.bindBuffer(gl.ARRAY_BUFFER, buffers[name].buf);
      gl.vertexAttribPointer(buffers[name].loc, 3, gl.FLOAT, false, 0, 0);
    }
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, buffers.index);
    gl.drawElements(gl.TRIANGLES, FACES.length, gl.UNSIGNED_INT, 0);
    document.body.dataset.frames = String(Number(document.body.dataset.frames || 0) + 1);
  }

  let drag = null;
  canvas.addEventListener("pointerdown", function (ev) {
    drag = { x: ev.clientX, y: ev.clientY, pan: ev.button === 2 || ev.shiftKey };
    canvas.setPointerCapture(ev.pointerId);
    canvas.style.cursor = "grabbing";
  });
  canvas.addEventListener("pointerup", function (ev) {
    drag = null;
    canvas.releasePointerCapture(ev.pointerId);
    canvas.style.cursor = "grab";
  });
  canvas.addEventListener("contextmenu", function (ev) { ev.preventDefault(); });
  canvas.addEventListener("pointermove", function (ev) {
    if (drag) {
      const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
      drag.x = ev.clientX; drag.y = ev.clientY;
      if (drag.pan) {
        const B = basis(), s = 2 * cam.dist * Math.tan(FOV / 2) / Math.max(1, canvas.clientHeight);
        for (let a = 0; a < 3; a++) cam.target[a] += s * (-dx * B.r[a] + dy * B.u[a]);
      } else orbit(-dx * 0.01, dy * 0.01);
      render();
    } else hover(ev);
  });
  canvas.addEventListener("wheel", function (ev) {
    ev.preventDefault();
    zoom(Math.exp(ev.deltaY * 0.001));
  }, { passive: false });
  canvas.addEventListener("keydown", function (ev) {
    const step = 5 * Math.PI / 180;
    const keys = {
      ArrowLeft: function () { orbit(step, 0); }, ArrowRight: function () { orbit(-step, 0); },
      ArrowUp: function () { orbit(0, step); }, ArrowDown: function () { orbit(0, -step); },
      "+": function () { zoom(1 / 1.15); }, "=": function () { zoom(1 / 1.15); },
      "-": function () { zoom(1.15); }, "0": function () { frame(); render(); },
    };
    if (keys[ev.key]) { ev.preventDefault(); keys[ev.key](); }
  });
  function orbit(dyaw, dpitch) {
    cam.yaw += dyaw;
    cam.pitch = Math.max(-1.55, Math.min(1.55, cam.pitch + dpitch));
    render();
  }
  function zoom(f) {
    cam.dist = Math.max(RADIUS * 0.05, Math.min(RADIUS * 50, cam.dist * f));
    render();
  }
  document.getElementById("reset-view").addEventListener("click", function () { frame(); render(); });

  // ------------------------------------------------------------------ hover: pick a vertex
  // The ray through the pointer against every triangle (Moller-Trumbore); the hit triangle's nearest corner.
  function pick(cx, cy) {
    const rect = canvas.getBoundingClientRect();
    const x = 2 * (cx - rect.left) / rect.width - 1, y = 1 - 2 * (cy - rect.top) / rect.height;
    const B = basis(), k = Math.tan(FOV / 2), aspect = rect.width / Math.max(1, rect.height);
    const dir = unit([0, 1, 2].map(function (a) { return B.f[a] + x * k * aspect * B.r[a] + y * k * B.u[a]; }));
    const o = B.e, P = current;
    let best = Infinity, bestFace = -1;
    for (let f = 0; f < FACES.length; f += 3) {
      const a = 3 * FACES[f], b = 3 * FACES[f + 1], c = 3 * FACES[f + 2];
      const e1 = [P[b] - P[a], P[b + 1] - P[a + 1], P[b + 2] - P[a + 2]];
      const e2 = [P[c] - P[a], P[c + 1] - P[a + 1], P[c + 2] - P[a + 2]];
      const p = cross(dir, e2), det = dot(e1, p);
      if (Math.abs(det) < 1e-18) continue;
      const s = [o[0] - P[a], o[1] - P[a + 1], o[2] - P[a + 2]];
      const u = dot(s, p) / det;
      if (u < 0 || u > 1) continue;
      const q = cross(s, e1), v = dot(dir, q) / det;
      if (v < 0 || u + v > 1) continue;
      const t = dot(e2, q) / det;
      if (t > 0 && t < best) { best = t; bestFace = f; }
    }
    if (bestFace < 0) return -1;
    const hit = [0, 1, 2].map(function (a) { return o[a] + best * dir[a]; });
    let vertex = -1, dmin = Infinity;
    for (let j = 0; j < 3; j++) {
      const i = FACES[bestFace + j];
      const d = Math.hypot(P[3 * i] - hit[0], P[3 * i + 1] - hit[1], P[3 * i + 2] - hit[2]);
      if (d < dmin) { dmin = d; vertex = i; }
    }
    return vertex;
  }
  const readout = document.getElementById("readout");
  let hoverPending = null;
  function hover(ev) {
    if (hoverPending) { hoverPending = ev; return; }
    hoverPending = ev;
    requestAnimationFrame(function () {
      const e = hoverPending;
      hoverPending = null;
      show(pick(e.clientX, e.clientY));
    });
  }
  function show(i) {
    if (i < 0) { readout.textContent = "Hover the mesh for a vertex's D_focal, D_falloff and weights."; return; }
    const lines = ["vertex " + i];
    const d = DEF[state.active];
    if (d) {
      lines.push(d.name + ": D_focal " + fmt(d.dFocal[i], 4) + "   D_falloff " + fmt(d.dFalloff[i], 4) +
        "   W " + fmt(d.weights[i], 3));
    }
    if (DEF.length) {
      lines.push("blended weights: " + DEF.map(function (x) { return x.name + " " + fmt(x.blended[i], 3); }).join(", "));
    }
    readout.textContent = lines.join("\n");
    readout.dataset.vertex = String(i);
  }

  // ------------------------------------------------------------------ the panel
  function legend() {
    const box = document.getElementById("legend");
    box.textContent = "";
    const swatch = function (rgb, label) {
      const s = document.createElement("span");
      s.className = "swatch";
      s.style.background = "rgb(" + rgb.map(function (v) { return Math.round(255 * v); }).join(",") + ")";
      box.appendChild(s);
      box.appendChild(document.createTextNode(label));
    };
    if (state.display === "regions") {
      swatch(COLORS.focal, "focal"); swatch(COLORS.falloff, "falloff"); swatch(COLORS.unaffected, "unaffected");
      swatch(COLORS.focal_inferred, "inferred focal"); swatch(COLORS.unaffected_inferred, "inferred edge");
    } else if (state.display === "weights") {
      box.appendChild(document.createTextNode("weight 0"));
      const r = document.createElement("span");
      r.className = "ramp";
      const c = function (v) { return "rgb(" + v.map(function (x) { return Math.round(255 * x); }).join(",") + ")"; };
      r.style.background = "linear-gradient(to right," + c(COLORS.light) + "," + c(COLORS.dark) + ")";
      box.appendChild(r);
      box.appendChild(document.createTextNode("1"));
    } else {
      for (const d of DEF) if (d.visible) swatch(d.color, d.name);
    }
  }
  document.getElementById("title").textContent = DATA.title;
  const joints = DEF.filter(function (d) { return d.joint; }).length;
  document.getElementById("summary").textContent = DATA.mesh + ": " + N + " vertices, " + DATA.n_faces +
    " faces, " + DEF.length + " deformer" + (DEF.length === 1 ? "" : "s") + ", blend \u201c" + DATA.blend +
    "\u201d, " + joints + " posable joint" + (joints === 1 ? "" : "s") + ".";
  for (const input of document.querySelectorAll("input[name=display]")) {
    input.addEventListener("change", function () { state.display = input.value; recolor(); });
  }
  document.getElementById("gradations").addEventListener("change", function (ev) {
    state.gradations = ev.target.checked;
    recolor();
  });

  const list = document.getElementById("deformers");
  DEF.forEach(function (d, j) {
    const li = document.createElement("li");
    const radio = document.createElement("input");
    radio.type = "radio"; radio.name = "active"; radio.checked = j === state.active; radio.id = "active-" + j;
    radio.setAttribute("aria-label", "Show " + d.name + " in the Regions and Weights displays");
    radio.addEventListener("change", function () { state.active = j; recolor(); });
    const sw = document.createElement("span");
    sw.className = "swatch"; sw.style.background = d.hex;
    const name = document.createElement("label");
    name.className = "name"; name.htmlFor = radio.id;
    name.textContent = d.name + (d.locked ? " (locked)" : "") + (d.control && !d.joint ? " (" + d.control + " control, shown at rest)" : "");
    const vis = document.createElement("input");
    vis.type = "checkbox"; vis.checked = d.visible; vis.id = "visible-" + j;
    vis.setAttribute("aria-label", "Show " + d.name + " in the Blend display");
    vis.addEventListener("change", function () { d.visible = vis.checked; recolor(); });
    const visLabel = document.createElement("label");
    visLabel.htmlFor = vis.id; visLabel.textContent = "show";
    li.append(radio, sw, name, vis, visLabel);
    list.appendChild(li);
  });
  if (!DEF.length) list.textContent = "This rig has no deformers.";

  const pose = document.getElementById("pose");
  const AXES = ["X", "Y", "Z"];
  DEF.forEach(function (d, j) {
    if (!d.joint) return;
    const box = document.createElement("fieldset");
    box.className = "joint";
    const lg = document.createElement("legend");
    lg.textContent = d.name + " joint";
    box.appendChild(lg);
    const lim = DATA.scale / 4;
    for (let k = 0; k < 6; k++) {
      const move = k < 3;
      const row = document.createElement("div");
      row.className = "row";
      const id = "pose-" + j + "-" + k;
      const label = document.createElement("label");
      label.htmlFor = id;
      label.textContent = (move ? "Move " : "Rotate ") + AXES[k % 3];
      const input = document.createElement("input");
      input.type = "range"; input.id = id;
      input.min = String(move ? -lim : -180); input.max = String(move ? lim : 180);
      input.step = String(move ? lim / 250 : 1); input.value = "0";
      input.setAttribute("aria-label", d.name + ": " + label.textContent + (move ? "" : " (degrees)"));
      const out = document.createElement("output");
      out.htmlFor = id;
      const digits = move ? Math.max(0, 3 - Math.floor(Math.log10(lim))) : 0;
      const update = function () {
        const step = Number(input.step);
        d.pose[k] = Math.round(Number(input.value) / step) * step + 0; // no "-0.0000" from float snapping
        out.textContent = move ? d.pose[k].toFixed(digits) : d.pose[k].toFixed(0) + "\u00b0";
        input.setAttribute("aria-valuetext", out.textContent);
      };
      update();
      input.addEventListener("input", function () { update(); deform(); });
      d.sliders.push({ input: input, update: update });
      row.append(label, input, out);
      box.appendChild(row);
    }
    pose.appendChild(box);
  });
  if (!joints) {
    pose.textContent = "No joint (matrix) controls in this rig: nothing to pose.";
    document.getElementById("rest-pose").hidden = true;
  }
  document.getElementById("rest-pose").addEventListener("click", function () {
    for (const d of DEF) for (const s of d.sliders) { s.input.value = "0"; s.update(); }
    deform();
  });

  for (const input of document.querySelectorAll("input[name=display]")) input.checked = input.value === state.display;
  window.addEventListener("resize", render);
  recolor();
  deform();

  // A small read-only handle for tests and the curious: the deformed positions and a pick.
  window.falloffPage = {
    positions: function () { return Array.from(current); },
    pick: pick,
    state: state,
  };
  document.body.dataset.ready = "1";
})();
