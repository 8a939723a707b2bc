// The 3D viewer of a study's report (the data format is documented in
// src/pipeline/study/viewer.rs). Loaded as an inline module: three.js comes from the text of the
// text/plain script element #viewer-three, imported through a blob: URL, so the page needs no
// network and no file beside it.
const status = document.getElementById('viewer-status');
const canvas = document.getElementById('viewer-canvas');
const select = document.getElementById('viewer-select');
const frameBox = document.getElementById('viewer-frame');
const slider = document.getElementById('viewer-slider');
const frameLabel = document.getElementById('viewer-frame-label');

function bytes(b64) {
  const s = atob(b64);
  const a = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
  return a;
}

// Little-endian unsigned integers of `bits` bits.
function ints(b64, bits) {
  const b = bytes(b64);
  const v = new DataView(b.buffer);
  const w = bits / 8;
  const out = bits === 16 ? new Uint16Array(b.length / w) : new Uint32Array(b.length / w);
  for (let i = 0; i < out.length; i++) out[i] = bits === 16 ? v.getUint16(w * i, true) : v.getUint32(w * i, true);
  return out;
}

// A frame {min, max, q}: q holds 16-bit codes c, x = min + (max − min) c / 65535 per axis.
function points(f) {
  const q = ints(f.q, 16);
  const out = new Float32Array(q.length);
  for (let i = 0; i < q.length; i += 3) {
    for (let c = 0; c < 3; c++) out[i + c] = f.min[c] + (f.max[c] - f.min[c]) * (q[i + c] / 65535);
  }
  return out;
}

async function start() {
  const data = JSON.parse(document.getElementById('viewer-data').textContent);
  const url = URL.createObjectURL(new Blob([document.getElementById('viewer-three').textContent], { type: 'text/javascript' }));
  const THREE = await import(url);
  URL.revokeObjectURL(url);

  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(0xffffff, 1);
  const scene = new THREE.Scene();
  const camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0.01, 100);
  // The study's view, as in the pictures: the camera's axes in the mean's upright frame.
  const toward = new THREE.Vector3(...data.view.toward);
  const right0 = new THREE.Vector3(...data.view.right);
  camera.up.set(...data.view.up);

  const geometry = new THREE.BufferGeometry();
  const n = data.k.count;
  geometry.setIndex(new THREE.BufferAttribute(ints(data.faces.b64, data.faces.bits), 1));
  geometry.setAttribute('sphere', new THREE.BufferAttribute(points(data.k), 3));
  const position = new THREE.BufferAttribute(new Float32Array(3 * n), 3);
  geometry.setAttribute('position', position);
  // Per-vertex colours of K (the per-vertex tests), chosen in #viewer-color.
  const vcolor = new THREE.BufferAttribute(new Float32Array(3 * n), 3);
  geometry.setAttribute('vcolor', vcolor);
  const c = data.checker;
  const material = new THREE.ShaderMaterial({
    uniforms: {
      squares: { value: c.squares },
      colorA: { value: new THREE.Vector3(...c.colors[0].map((x) => x / 255)) },
      colorB: { value: new THREE.Vector3(...c.colors[1].map((x) => x / 255)) },
      light: { value: new THREE.Vector3(...data.light).normalize() },
      ambient: { value: data.ambient },
      diffuse: { value: data.diffuse },
      useColor: { value: 0.0 },
    },
    vertexShader: `
      attribute vec3 sphere;
      attribute vec3 vcolor;
      varying vec3 vSphere;
      varying vec3 vNormal;
      varying vec3 vColor;
      void main() {
        vSphere = sphere;
        vColor = vcolor;
        vNormal = normalMatrix * normal;
        gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
      }`,
    // The checkerboard of the PNGs (Procedural::Checkerboard at the interpolated K point) and
    // their shading: albedo × (ambient + diffuse max(0, n·l)), two-sided, light fixed to the
    // camera.
    fragmentShader: `
      uniform float squares;
      uniform vec3 colorA;
      uniform vec3 colorB;
      uniform vec3 light;
      uniform float ambient;
      uniform float diffuse;
      uniform float useColor;
      varying vec3 vSphere;
      varying vec3 vNormal;
      varying vec3 vColor;
      const float PI_ = 3.141592653589793;
      void main() {
        vec3 p = normalize(vSphere);
        float u = (atan(p.y, p.x) + PI_) / (2.0 * PI_);
        float v = (atan(p.z, length(p.xy)) + 0.5 * PI_) / PI_;
        float i = clamp(floor(u * squares), 0.0, squares - 1.0);
        float j = clamp(floor(v * squares / 2.0), 0.0, squares / 2.0 - 1.0);
        vec3 albedo = mod(i + j, 2.0) < 0.5 ? colorA : colorB;
        if (useColor > 0.5) albedo = vColor;
        vec3 nn = normalize(vNormal);
        if (nn.z < 0.0) nn = -nn;
        float shade = ambient + diffuse * max(dot(nn, light), 0.0);
        gl_FragColor = vec4(albedo * shade, 1.0);
      }`,
    side: THREE.DoubleSide,
  });
  const mesh = new THREE.Mesh(geometry, material);
  mesh.frustumCulled = false;
  const pivot = new THREE.Group();
  pivot.add(mesh);
  scene.add(pivot);

  // Decoded frames and framing per entry, over all its frames: the centre of the projected
  // bounding box in the study's view (so the first frame is centred), its width and height on
  // screen, and the radius about that centre (for the depth range).
  const cache = new Map();
  function decoded(index) {
    if (!cache.has(index)) {
      const frames = data.shapes[index].frames.map(points);
      const up0 = new THREE.Vector3(...data.view.up);
      const lo = [Infinity, Infinity, Infinity];
      const hi = [-Infinity, -Infinity, -Infinity];
      const axes = [right0, up0, toward];
      for (const f of frames) {
        for (let i = 0; i < f.length; i += 3) {
          for (let k = 0; k < 3; k++) {
            const t = axes[k].x * f[i] + axes[k].y * f[i + 1] + axes[k].z * f[i + 2];
            lo[k] = Math.min(lo[k], t);
            hi[k] = Math.max(hi[k], t);
          }
        }
      }
      const mid = lo.map((x, k) => 0.5 * (x + hi[k]));
      const centre = [0, 1, 2].map((c) => mid[0] * right0.getComponent(c) + mid[1] * up0.getComponent(c) + mid[2] * toward.getComponent(c));
      let r2 = 0;
      for (const f of frames) {
        for (let i = 0; i < f.length; i += 3) {
          const dx = f[i] - centre[0];
          const dy = f[i + 1] - centre[1];
          const dz = f[i + 2] - centre[2];
          r2 = Math.max(r2, dx * dx + dy * dy + dz * dz);
        }
      }
      const radius = Math.sqrt(r2) || 1;
      const width = hi[0] - lo[0] || radius;
      const height = hi[1] - lo[1] || radius;
      cache.set(index, { frames, centre, radius, width, height });
    }
    return cache.get(index);
  }

  let zoom = 1;
  let radius = 1;
  let box = [2, 2];
  function render() {
    const w = canvas.clientWidth || 640;
    const h = canvas.clientHeight || 480;
    renderer.setSize(w, h, false);
    // At zoom 1 the projected bounding box covers data.fill of the canvas along the side it
    // fills first (the visible world extent is 2 half w / s by 2 half h / s).
    const s = Math.min(w, h);
    const half = Math.max((box[0] * s) / (2 * data.fill * w), (box[1] * s) / (2 * data.fill * h)) / zoom;
    camera.left = (-half * w) / s;
    camera.right = (half * w) / s;
    camera.top = (half * h) / s;
    camera.bottom = (-half * h) / s;
    camera.near = 0.01 * radius;
    camera.far = 20 * radius;
    camera.position.copy(toward).multiplyScalar(10 * radius);
    camera.lookAt(0, 0, 0);
    camera.updateProjectionMatrix();
    renderer.render(scene, camera);
  }

  let current = -1;
  let frame = 0;
  function show(index, f) {
    index = Math.max(0, Math.min(data.shapes.length - 1, Math.floor(Number(index)) || 0));
    const entry = data.shapes[index];
    const d = decoded(index);
    f = Math.max(0, Math.min(entry.frames.length - 1, Math.floor(Number(f)) || 0));
    position.array.set(d.frames[f]);
    position.needsUpdate = true;
    geometry.computeVertexNormals();
    mesh.position.set(-d.centre[0], -d.centre[1], -d.centre[2]);
    radius = d.radius;
    box = [d.width, d.height];
    current = index;
    frame = f;
    select.value = String(index);
    const many = entry.frames.length > 1;
    frameBox.hidden = !many;
    slider.max = String(entry.frames.length - 1);
    slider.value = String(f);
    frameLabel.textContent = many ? entry.frame_labels[f] : '';
    render();
  }

  function fromHash() {
    const h = new URLSearchParams(location.hash.replace(/^#/, ''));
    if (!h.has('viewer')) return false;
    show(h.get('viewer'), h.get('frame') || 0);
    return true;
  }
  function toHash() {
    history.replaceState(null, '', `#viewer=${current}&frame=${frame}`);
  }

  const colorSelect = document.getElementById('viewer-color');
  const colorLegend = document.getElementById('viewer-color-legend');
  function colour(index) {
    const c = (data.colorings || [])[Number(index)];
    if (!c) {
      material.uniforms.useColor.value = 0.0;
      if (colorLegend) colorLegend.textContent = '';
    } else {
      const rgb = bytes(c.rgb);
      for (let i = 0; i < rgb.length; i++) vcolor.array[i] = rgb[i] / 255;
      vcolor.needsUpdate = true;
      material.uniforms.useColor.value = 1.0;
      if (colorLegend) colorLegend.textContent = c.legend;
    }
    render();
  }
  if (colorSelect) colorSelect.addEventListener('change', () => colour(colorSelect.value));
  window.viewerColour = colour;

  select.addEventListener('change', () => {
    show(select.value, 0);
    toHash();
  });
  slider.addEventListener('input', () => {
    show(current, slider.value);
    toHash();
  });
  window.addEventListener('hashchange', fromHash);
  window.addEventListener('resize', render);

  // Turning: a drag turns the shape about the screen's vertical and horizontal axes; the wheel
  // or a pinch zooms; a double click resets.
  const pointers = new Map();
  let pinch = 0;
  canvas.addEventListener('pointerdown', (e) => {
    try {
      canvas.setPointerCapture(e.pointerId);
    } catch {
      // A pointer the browser no longer tracks: turn without capture.
    }
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
  });
  const forget = (e) => {
    pointers.delete(e.pointerId);
    pinch = 0;
  };
  canvas.addEventListener('pointerup', forget);
  canvas.addEventListener('pointercancel', forget);
  canvas.addEventListener('pointermove', (e) => {
    const last = pointers.get(e.pointerId);
    if (!last) return;
    if (pointers.size === 2) {
      pointers.set(e.pointerId, [e.clientX, e.clientY]);
      const [a, b] = [...pointers.values()];
      const dist = Math.hypot(a[0] - b[0], a[1] - b[1]);
      if (pinch > 0) zoom = Math.min(20, Math.max(0.2, (zoom * dist) / pinch));
      pinch = dist;
      render();
      return;
    }
    const dx = e.clientX - last[0];
    const dy = e.clientY - last[1];
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    const speed = 4 / Math.max(200, Math.min(canvas.clientWidth, canvas.clientHeight));
    const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
    const up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
    const q = new THREE.Quaternion().setFromAxisAngle(up, dx * speed);
    q.multiply(new THREE.Quaternion().setFromAxisAngle(right, dy * speed));
    pivot.quaternion.premultiply(q);
    render();
  });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    zoom = Math.min(20, Math.max(0.2, zoom * Math.exp(-0.001 * e.deltaY)));
    render();
  }, { passive: false });
  canvas.addEventListener('dblclick', () => {
    pivot.quaternion.identity();
    zoom = 1;
    render();
  });

  window.viewerShow = (index, f) => show(index, f ?? 0);
  // The share of the canvas the current entry covers at zoom 1, unturned: its projected box
  // over the canvas's width and height (for tests of the framing).
  window.viewerFraming = () => {
    const w = canvas.clientWidth || 640;
    const h = canvas.clientHeight || 480;
    const s = Math.min(w, h);
    const half = Math.max((box[0] * s) / (2 * data.fill * w), (box[1] * s) / (2 * data.fill * h));
    return { width: (box[0] * s) / (2 * half * w), height: (box[1] * s) / (2 * half * h) };
  };
  if (!fromHash()) show(0, 0);
  status.textContent = '';
  window.viewerReady = true;
}

start().catch((e) => {
  status.textContent = `The 3D viewer could not start: ${e && e.message ? e.message : e}`;
  window.viewerFailed = String(e);
  throw e;
});
