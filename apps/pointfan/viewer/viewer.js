// pointfan's 3D viewer (written into OUT/viewer/ by apps/pointfan/viewer.cpp). Plain script, no
// module, no fetch: the page works offline and opened as file://. Reads window.pfViewerManifest
// (manifest.js) and window.pfViewerModels (models/*.js, base64 payloads), draws every model in its
// own WebGL canvas with ONE shared camera, and exposes window.pfViewer for scripts and tests.
(function () {
  'use strict';

  var root = document.getElementById('pf-viewer');
  var manifest = window.pfViewerManifest;
  var resolveReady;
  var api = {
    isReady: false,
    ready: new Promise(function (resolve) { resolveReady = resolve; }),
    setCamera: function () {},
    getCameras: function () { return []; },
    renderNow: function () {}
  };
  window.pfViewer = api;

  function finish(status, ok) {
    if (root) root.setAttribute('data-status', status);
    api.isReady = ok;
    resolveReady(ok);
  }
  function say(text) {
    var note = root.querySelector('.pf-viewer-nowebgl');
    note.textContent = text;
    note.hidden = false;
  }

  if (!root) return;
  if (!manifest || !window.THREE || !THREE.OrbitControls || !window.pfViewerModels) {
    say('The viewer\'s scripts did not load (viewer/ folder missing beside the page?): the still ' +
        'images show the same models.');
    finish('missing-scripts', false);
    return;
  }

  // A probe context, released at once: three.js would log an error itself when WebGL is off.
  function webglAvailable() {
    try {
      var probe = document.createElement('canvas');
      var gl = probe.getContext('webgl') || probe.getContext('experimental-webgl');
      if (!gl) return false;
      var lose = gl.getExtension('WEBGL_lose_context');
      if (lose) lose.loseContext();
      return true;
    } catch (e) {
      return false;
    }
  }
  if (!webglAvailable()) {
    say('WebGL is not available in this browser: the still images of the report show the same ' +
        'models.');
    finish('no-webgl', false);
    return;
  }

  // --- the shading of the Embree stills (eval/renderer.cpp, eval/camera.cpp defaultLightRig) ---
  function unit(x, y, z) { var n = Math.sqrt(x * x + y * y + z * z); return [x / n, y / n, z / n]; }
  var rig = [[unit(-0.45, 0.6, 0.66), 0.65], [unit(0.7, 0.1, 0.7), 0.25], [[0, 0, 1], 0.15]];
  function glslVec(v) { return 'vec3(' + v.map(function (x) { return x.toFixed(8); }).join(', ') + ')'; }
  var lightCode = rig.map(function (l) {
    return '  I += light(n, view, ' + glslVec(l[0]) + ', ' + l[1].toFixed(4) + ');\n';
  }).join('');
  var viridisGlsl =
    'vec3 viridis(float t) {\n' +
    '  const vec3 c0 = vec3(0.2777273272234177, 0.005407344544966578, 0.3340998053353061);\n' +
    '  const vec3 c1 = vec3(0.1050930431085774, 1.404613529898575, 1.384590162594685);\n' +
    '  const vec3 c2 = vec3(-0.3308618287255563, 0.214847559468213, 0.09509516302823659);\n' +
    '  const vec3 c3 = vec3(-4.634230498983486, -5.799100973351585, -19.33244095627987);\n' +
    '  const vec3 c4 = vec3(6.228269936347081, 14.17993336680509, 56.69055260068105);\n' +
    '  const vec3 c5 = vec3(4.776384997670288, -13.74514537774601, -65.35303263337234);\n' +
    '  const vec3 c6 = vec3(-5.435455855934631, 4.645852612178535, 26.3124352495832);\n' +
    '  return c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * (c5 + t * c6)))));\n' +
    '}\n';
  var C = [[0.2777273272234177, 0.005407344544966578, 0.3340998053353061],
    [0.1050930431085774, 1.404613529898575, 1.384590162594685],
    [-0.3308618287255563, 0.214847559468213, 0.09509516302823659],
    [-4.634230498983486, -5.799100973351585, -19.33244095627987],
    [6.228269936347081, 14.17993336680509, 56.69055260068105],
    [4.776384997670288, -13.74514537774601, -65.35303263337234],
    [-5.435455855934631, 4.645852612178535, 26.3124352495832]];
  function viridis(t) {
    var rgb = [];
    for (var k = 0; k < 3; ++k) {
      var v = C[6][k];
      for (var i = 5; i >= 0; --i) v = C[i][k] + t * v;
      rgb.push(Math.round(255 * Math.min(1, Math.max(0, v))));
    }
    return 'rgb(' + rgb.join(',') + ')';
  }

  var vertexShader = [
    'attribute float distance;',
    'uniform float uPointSize;',
    'varying vec3 vNormal;',
    'varying vec3 vViewPosition;',
    'varying float vDistance;',
    'void main() {',
    '  vec4 mv = modelViewMatrix * vec4(position, 1.0);',
    '  vViewPosition = mv.xyz;',
    '  vNormal = normalMatrix * normal;',
    '  vDistance = distance;',
    '  gl_PointSize = uPointSize;',
    '  gl_Position = projectionMatrix * mv;',
    '}'].join('\n');
  var fragmentShader =
    'uniform float uFlat;\nuniform float uHasNormals;\nuniform float uPoints;\n' +
    'uniform float uDistances;\nuniform float uScaleMax;\n' +
    'varying vec3 vNormal;\nvarying vec3 vViewPosition;\nvarying float vDistance;\n' + viridisGlsl +
    // Embree's Phong: albedo 0.85, specular 0.2 with exponent 32, ambient 0.08, two-sided.
    'float light(vec3 n, vec3 view, vec3 l, float w) {\n' +
    '  float diffuse = max(0.0, dot(n, l));\n' +
    '  vec3 r = 2.0 * dot(n, l) * n - l;\n' +
    '  float s = diffuse > 0.0 ? pow(max(0.0, dot(r, view)), 32.0) : 0.0;\n' +
    '  return w * (0.85 * diffuse + 0.2 * s);\n' +
    '}\n' +
    'void main() {\n' +
    '  vec3 view = normalize(-vViewPosition);\n' +
    '  vec3 n = view;\n' +
    '  if (uPoints < 0.5) {\n' +
    '    vec3 ng = cross(dFdx(vViewPosition), dFdy(vViewPosition));\n' +
    '    if (length(ng) > 0.0) n = normalize(ng);\n' +
    '  }\n' +
    '  if ((uFlat < 0.5 || uPoints > 0.5) && uHasNormals > 0.5 && length(vNormal) > 1e-6)\n' +
    '    n = normalize(vNormal);\n' +
    '  if (dot(n, view) < 0.0) n = -n;\n' +
    '  float I = 0.08;\n' + lightCode +
    '  vec3 albedo = uDistances > 0.5 ? viridis(clamp(vDistance / uScaleMax, 0.0, 1.0)) : vec3(1.0);\n' +
    '  gl_FragColor = vec4(clamp(albedo * I, 0.0, 1.0), 1.0);\n' +
    '}\n';

  // --- models ---
  function decode(b64, Type) {
    var s = atob(b64);
    var bytes = new Uint8Array(s.length);
    for (var i = 0; i < s.length; ++i) bytes[i] = s.charCodeAt(i);
    return new Type(bytes.buffer);
  }
  function geometryOf(payload) {
    var g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(decode(payload.positions, Float32Array), 3));
    if (payload.normals) {
      g.setAttribute('normal', new THREE.BufferAttribute(decode(payload.normals, Int16Array), 3, true));
    }
    if (payload.distances) {
      g.setAttribute('distance', new THREE.BufferAttribute(decode(payload.distances, Float32Array), 1));
    }
    if (payload.indices) {
      var Type = payload.index_type === 'uint32' ? Uint32Array : Uint16Array;
      g.setIndex(new THREE.BufferAttribute(decode(payload.indices, Type), 1));
    }
    return g;
  }

  var scale = manifest.colour_scale;
  var origin = manifest.origin;
  var radius = Math.max(manifest.radius, 1e-9);
  var aspect = manifest.camera ? manifest.camera.width / manifest.camera.height : 1;
  var state = { flat: false, wireframe: false, distances: false };
  var views = [];
  var frame = 0;

  // Chromium keeps 16 WebGL contexts per page and drops the oldest beyond (three.js then fails).
  var MAX_VIEWS = 16;
  var cells = root.querySelectorAll('.pf-viewer-cell');
  for (var i = 0; i < manifest.models.length; ++i) {
    var info = manifest.models[i];
    var payload = window.pfViewerModels[info.name];
    var holder = cells[i].querySelector('.pf-viewer-canvas');
    if (!payload) {
      holder.textContent = 'models/' + info.file + ' did not load.';
      continue;
    }
    if (views.length >= MAX_VIEWS) {
      holder.textContent = 'Not drawn: a browser page keeps at most ' + MAX_VIEWS + ' WebGL views ' +
        '(the still images show this model).';
      continue;
    }
    var canvas = document.createElement('canvas');
    canvas.setAttribute('data-model', info.name);
    canvas.setAttribute('aria-label', '3D view of ' + info.name);
    holder.appendChild(canvas);
    // Chromium keeps 16 WebGL contexts per page and drops the oldest beyond: say so in its cell.
    canvas.addEventListener('webglcontextlost', function (event) {
      event.preventDefault();
      var note = document.createElement('p');
      note.className = 'pf-viewer-lost';
      note.textContent = 'This view was released by the browser (too many 3D views in one page).';
      event.target.parentNode.appendChild(note);
    });
    var renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setClearColor(0x000000, 1);
    var points = info.kind === 'points';
    var material = new THREE.ShaderMaterial({
      vertexShader: vertexShader,
      fragmentShader: fragmentShader,
      extensions: { derivatives: true },
      side: THREE.DoubleSide,
      polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
      uniforms: {
        uFlat: { value: 0 }, uHasNormals: { value: payload.normals ? 1 : 0 },
        uPoints: { value: points ? 1 : 0 }, uDistances: { value: 0 },
        uScaleMax: { value: scale ? scale.max : 1 }, uPointSize: { value: 2 * (window.devicePixelRatio || 1) }
      }
    });
    var geometry = geometryOf(payload);
    var object = points ? new THREE.Points(geometry, material) : new THREE.Mesh(geometry, material);
    var scene = new THREE.Scene();
    scene.add(object);
    views.push({ name: info.name, info: info, canvas: canvas, renderer: renderer, scene: scene,
      geometry: geometry, material: material, wire: null, hasDistances: !!payload.distances,
      last: null });
  }
  if (views.length === 0) {
    say('No model of the viewer loaded.');
    finish('missing-models', false);
    return;
  }

  // --- one camera for every canvas ---
  var camera = new THREE.PerspectiveCamera(40, aspect, radius * 1e-3, radius * 10);
  var target = new THREE.Vector3();
  var controls = [];

  function makeControls() {
    controls.forEach(function (c) { c.dispose(); });
    controls = views.map(function (v) {
      var c = new THREE.OrbitControls(camera, v.canvas);
      c.target = target;  // shared: a pan in one canvas moves the target of all
      c.enableKeys = false;
      c.screenSpacePanning = true;
      c.addEventListener('change', schedule);
      return c;
    });
  }

  function toLocal(p) { return new THREE.Vector3(p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]); }
  function toWorld(v) { return [v.x + origin[0], v.y + origin[1], v.z + origin[2]]; }

  function setCamera(json) {
    placeCamera(json);
    renderNow();
  }
  // OrbitControls turn the camera about its `up`. A camera given with its own tilted y axis as
  // up (an orbit camera above the equator) would then orbit about a tilted axis: where a world
  // axis gives the very same view (same up once made perpendicular to the view), orbit about it.
  function orbitAxis(up, view) {
    var f = view.clone().normalize();
    var perp = function (v) { return v.clone().addScaledVector(f, -v.dot(f)).normalize(); };
    var given = perp(up.clone().normalize());
    // Every axis in the plane of the view and `up` gives that view: the one nearest `up` wins.
    var best = null;
    [[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]].forEach(function (xyz) {
      var a = new THREE.Vector3(xyz[0], xyz[1], xyz[2]);
      if (Math.abs(a.dot(f)) > 0.99 || perp(a).dot(given) < 1 - 1e-12) return;
      if (!best || a.dot(given) > best.dot(given)) best = a;
    });
    return best || up.clone().normalize();
  }

  function placeCamera(json) {
    var eye = toLocal(json.eye);
    var look = toLocal(json.target);
    var up = orbitAxis(new THREE.Vector3(json.up[0], json.up[1], json.up[2]), look.clone().sub(eye));
    var upChanged = camera.up.distanceTo(up) > 1e-12;
    camera.up.copy(up);
    camera.position.copy(eye);
    target.copy(look);
    if (json.fov_deg) camera.fov = json.fov_deg;
    camera.lookAt(target);
    if (upChanged || controls.length === 0) makeControls();
  }

  function fittedCamera() {
    var fov = 40;
    var d = 1.15 * radius / Math.sin(Math.min(fov, 2 * Math.atan(Math.tan(fov * Math.PI / 360) * aspect) * 180 / Math.PI) * Math.PI / 360);
    var e = 15 * Math.PI / 180;
    return { eye: toWorld(new THREE.Vector3(0, d * Math.sin(e), d * Math.cos(e))), target: origin.slice(),
      up: [0, 1, 0], fov_deg: fov };
  }
  function homeCamera() { return manifest.camera || fittedCamera(); }

  function renderView(v) {
    // Near and far planes around the models' bounding sphere (centred at the origin).
    var d = camera.position.length();
    camera.near = Math.max(radius * 1e-3, d - 1.5 * radius);
    camera.far = d + 1.5 * radius;
    camera.aspect = aspect;
    camera.updateProjectionMatrix();
    v.renderer.render(v.scene, camera);
    v.last = { eye: toWorld(camera.position), target: toWorld(target),
      up: [camera.up.x, camera.up.y, camera.up.z], fov_deg: camera.fov, aspect: camera.aspect,
      matrix: camera.matrixWorld.elements.slice(), frame: frame };
  }
  function renderNow() {
    ++frame;
    views.forEach(renderView);
  }
  var pending = false;
  function schedule() {
    if (pending) return;
    pending = true;
    requestAnimationFrame(function () { pending = false; renderNow(); });
  }

  function resize() {
    views.forEach(function (v) {
      // Whole CSS pixels (clientWidth rounds down): the drawing buffer maps 1:1 onto the screen.
      var w = Math.max(1, v.canvas.parentNode.clientWidth);
      v.renderer.setSize(w, Math.max(1, Math.round(w / aspect)), true);
    });
    renderNow();
  }

  // --- toolbar ---
  function applyState() {
    views.forEach(function (v) {
      v.material.uniforms.uFlat.value = state.flat ? 1 : 0;
      v.material.uniforms.uDistances.value = state.distances && v.hasDistances ? 1 : 0;
      if (state.wireframe && !v.wire && v.info.kind === 'triangles') {
        v.wire = new THREE.LineSegments(new THREE.WireframeGeometry(v.geometry),
          new THREE.LineBasicMaterial({ color: 0x1f4fd8, transparent: true, opacity: 0.5 }));
        v.scene.add(v.wire);
      }
      if (v.wire) v.wire.visible = state.wireframe;
    });
    var legend = root.querySelector('.pf-viewer-legend');
    if (legend) legend.hidden = !(state.distances && scale);
    // The toolbar shows the state, however it was set (setOptions, a click).
    root.querySelectorAll('[data-control]').forEach(function (input) {
      var what = input.getAttribute('data-control');
      if (what === 'shading') input.value = state.flat ? 'flat' : 'phong';
      else input.checked = state[what];
    });
    schedule();
  }

  function buildLegend() {
    var legend = root.querySelector('.pf-viewer-legend');
    if (!legend || !scale) return;
    var stops = [];
    for (var k = 0; k <= 10; ++k) stops.push(viridis(k / 10) + ' ' + (k * 10) + '%');
    var fmt = function (x) { return Number(x.toPrecision(3)).toString(); };
    var percent = 100 * scale.max / (2 * radius);
    legend.innerHTML =
      '<div class="pf-viewer-legend-title">' + scale.quantity + ' (' + scale.units + ')</div>' +
      '<div class="pf-viewer-legend-bar" style="background: linear-gradient(to right, ' +
      stops.join(', ') + ')"></div>' +
      '<div class="pf-viewer-legend-ticks"><span>' + fmt(scale.min) + '</span><span>' +
      fmt((scale.min + scale.max) / 2) + '</span><span>&ge; ' + fmt(scale.max) + '</span></div>' +
      '<div class="pf-viewer-legend-note">Top of the scale: ' + scale.max_is + '; ' +
      fmt(percent) + ' % of the bounding-sphere diameter. Models without distances stay grey.</div>';
  }

  root.querySelectorAll('[data-action]').forEach(function (button) {
    button.addEventListener('click', function () {
      var action = button.getAttribute('data-action');
      if (action === 'reset') setCamera(homeCamera());
      if (action === 'embree-view-0' && manifest.camera) {
        if (location.hash === '#embree-view-0') setCamera(manifest.camera);
        else location.hash = 'embree-view-0';
      }
    });
  });
  root.querySelectorAll('[data-control]').forEach(function (input) {
    input.addEventListener('change', function () {
      var what = input.getAttribute('data-control');
      if (what === 'shading') state.flat = input.value === 'flat';
      if (what === 'wireframe') state.wireframe = input.checked;
      if (what === 'distances') state.distances = input.checked;
      applyState();
    });
  });
  function fromHash() {
    if (location.hash === '#embree-view-0' && manifest.camera) setCamera(manifest.camera);
  }
  window.addEventListener('hashchange', fromHash);

  api.setCamera = setCamera;
  api.getCameras = function () {
    return views.map(function (v) {
      var c = JSON.parse(JSON.stringify(v.last));
      c.name = v.name;
      return c;
    });
  };
  api.renderNow = renderNow;
  api.embreeCamera = manifest.camera;
  api.setOptions = function (options) {
    ['flat', 'wireframe', 'distances'].forEach(function (k) { if (k in options) state[k] = !!options[k]; });
    applyState();
    renderNow();
  };

  buildLegend();
  placeCamera(location.hash === '#embree-view-0' && manifest.camera ? manifest.camera : homeCamera());
  resize();  // draws the first frame
  if (window.ResizeObserver) new ResizeObserver(resize).observe(root.querySelector('.pf-viewer-grid'));
  else window.addEventListener('resize', resize);
  finish('ready', true);
})();
