// The 3D replay of a run: three.js scene, a time slider, play/pause/speed, an orbiting camera.
// Bundled with three.js into ../viewer3d.js by scripts/build-viewer3d.sh (esbuild); the page
// (viewer3d.html) embeds that bundle and the run's data, so it opens from the file system offline.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

function decode(b64) {
  // base64 little-endian float32 -> Float32Array
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return new Float32Array(bytes.buffer);
}
function decodeIndex(b64) {
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return new Uint32Array(bytes.buffer);
}

function geometryOf(shape) {
  // z up in uneven; three.js primitives are built along +y and rotated here
  switch (shape.type) {
    case "mesh": {
      const g = new THREE.BufferGeometry();
      g.setAttribute("position", new THREE.BufferAttribute(decode(shape.vertices), 3));
      g.setIndex(new THREE.BufferAttribute(decodeIndex(shape.faces), 1));
      g.computeVertexNormals();
      return g;
    }
    case "box":
      return new THREE.BoxGeometry(shape.size[0], shape.size[1], shape.size[2]);
    case "sphere":
      return new THREE.SphereGeometry(shape.radius, 24, 16);
    case "cylinder":
      return new THREE.CylinderGeometry(shape.radius, shape.radius, shape.length, 24).rotateX(Math.PI / 2);
    case "capsule":
      return new THREE.CapsuleGeometry(shape.radius, shape.length, 6, 16).rotateX(Math.PI / 2);
    default:
      throw new Error("unknown shape " + shape.type);
  }
}

function main() {
  const data = JSON.parse(document.getElementById("uneven-data").textContent);
  const canvas = document.getElementById("scene");
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f4f0);
  THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  const [cx, cy, cz] = data.camera.target;
  camera.position.set(...data.camera.position);
  const controls = new OrbitControls(camera, canvas);
  controls.target.set(cx, cy, cz);
  controls.update();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a80, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(2, -3, 5);
  scene.add(sun);
  const grid = new THREE.GridHelper(4, 40, 0xbbbbbb, 0xdddddd);
  grid.rotateX(Math.PI / 2);
  scene.add(grid);

  const frames = data.t.length;
  const nGeoms = data.geometries.length;
  const poses = decode(data.poses); // frames x geoms x 7 (x, y, z, qx, qy, qz, qw)
  const objects = data.geometries.map((g) => {
    const material = new THREE.MeshStandardMaterial({
      color: new THREE.Color(g.color[0], g.color[1], g.color[2]),
      opacity: g.color[3],
      transparent: g.color[3] < 1,
      roughness: 0.7,
      metalness: 0.05,
      side: THREE.DoubleSide,
    });
    const mesh = new THREE.Mesh(geometryOf(g.shape), material);
    mesh.matrixAutoUpdate = true;
    scene.add(mesh);
    return mesh;
  });
  // overlays: points (CoM, its ground projection, CoPs) and arrows (contact wrenches)
  const points = (data.points || []).map((p) => {
    const m = new THREE.Mesh(
      new THREE.SphereGeometry(p.radius, 16, 12),
      new THREE.MeshBasicMaterial({ color: new THREE.Color(...p.color) })
    );
    scene.add(m);
    return { spec: p, mesh: m, xyz: decode(p.xyz) };
  });
  const arrows = (data.arrows || []).map((a) => {
    const h = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 0.1, new THREE.Color(...a.color).getHex());
    scene.add(h);
    return { spec: a, helper: h, origin: decode(a.origin), vector: decode(a.vector) };
  });

  const slider = document.getElementById("slider");
  slider.max = String(frames - 1);
  const timeLabel = document.getElementById("time");
  const playButton = document.getElementById("play");
  const speedSelect = document.getElementById("speed");
  const eventsList = document.getElementById("events");
  for (const e of data.events || []) {
    const li = document.createElement("li");
    li.textContent = `${e.time.toFixed(4)} s: ${e.label}`;
    li.onclick = () => setTime(e.time);
    eventsList.appendChild(li);
  }
  let frame = 0;
  let playing = false;
  let playStart = 0;
  let playFrom = 0;
  const duration = data.t[frames - 1];

  function show(k) {
    frame = Math.max(0, Math.min(frames - 1, k));
    for (let i = 0; i < nGeoms; i++) {
      const o = (frame * nGeoms + i) * 7;
      objects[i].position.set(poses[o], poses[o + 1], poses[o + 2]);
      objects[i].quaternion.set(poses[o + 3], poses[o + 4], poses[o + 5], poses[o + 6]);
    }
    for (const p of points) {
      p.mesh.position.set(p.xyz[3 * frame], p.xyz[3 * frame + 1], p.xyz[3 * frame + 2]);
    }
    for (const a of arrows) {
      const o = new THREE.Vector3(a.origin[3 * frame], a.origin[3 * frame + 1], a.origin[3 * frame + 2]);
      const v = new THREE.Vector3(a.vector[3 * frame], a.vector[3 * frame + 1], a.vector[3 * frame + 2]);
      const len = v.length() * a.spec.scale;
      a.helper.visible = len > 1e-6;
      if (a.helper.visible) {
        a.helper.position.copy(o);
        a.helper.setDirection(v.clone().normalize());
        a.helper.setLength(len, Math.min(0.04, 0.3 * len), Math.min(0.02, 0.15 * len));
      }
    }
    slider.value = String(frame);
    timeLabel.textContent = `${data.t[frame].toFixed(3)} / ${duration.toFixed(3)} s`;
  }
  function frameAt(time) {
    // the last sample at or before time
    let lo = 0, hi = frames - 1;
    if (time >= data.t[hi]) return hi;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (data.t[mid] <= time + 1e-12) lo = mid; else hi = mid - 1;
    }
    return lo;
  }
  function setTime(time) {
    show(frameAt(time));
    render();
  }
  function resize() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== w || canvas.height !== h) {
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
  }
  function render() {
    resize();
    renderer.render(scene, camera);
  }
  function tick(now) {
    if (playing) {
      const speed = parseFloat(speedSelect.value);
      const time = playFrom + ((now - playStart) / 1000) * speed;
      show(frameAt(time));
      if (time >= duration) {
        playing = false;
        playButton.textContent = "play";
      }
    }
    render();
    requestAnimationFrame(tick);
  }
  playButton.onclick = () => {
    playing = !playing;
    if (playing) {
      if (frame >= frames - 1) show(0);
      playStart = performance.now();
      playFrom = data.t[frame];
    }
    playButton.textContent = playing ? "pause" : "play";
  };
  speedSelect.onchange = () => {
    playStart = performance.now();
    playFrom = data.t[frame];
  };
  slider.oninput = () => {
    show(parseInt(slider.value, 10));
    if (playing) {
      playStart = performance.now();
      playFrom = data.t[frame];
    }
    render();
  };
  controls.addEventListener("change", render);
  document.getElementById("geometry").textContent = data.geometry_source;
  document.getElementById("title").textContent = data.title;
  const query = new URLSearchParams(window.location.search);
  show(query.has("t") ? frameAt(parseFloat(query.get("t"))) : 0);
  render();
  window.unevenViewer3d = {
    state: () => ({ frame, frames, time: data.t[frame], playing, speed: parseFloat(speedSelect.value) }),
    setTime,
    setCamera: (position, target) => {
      camera.position.set(...position);
      controls.target.set(...target);
      controls.update();
      render();
    },
    orbit: (angle) => {
      // rotate the camera about the vertical axis through the target by angle [rad]
      const offset = camera.position.clone().sub(controls.target);
      offset.applyAxisAngle(new THREE.Vector3(0, 0, 1), angle);
      camera.position.copy(controls.target).add(offset);
      controls.update();
      render();
    },
  };
  requestAnimationFrame(tick);
}

main();
