// The VMS viewer page: the G1's collision primitives (from /api/scene) drawn twice, the robot
// and its reference ghost, posed each frame from the link poses the server streams
// (/api/stream/CLIP, server-sent events); keybody targets and the goal window as dots; play,
// pause, speed, scrub, clip selector, follow camera and orbit. World frame z-up, metres.
// `window.vms` exposes the state to tests (frame shown, frames received, pause, seek).
import * as THREE from 'three';
import { OrbitControls } from '/vendor/three/OrbitControls.js';

const ROBOT = 0x3465c4, GHOST = 0xf58c1e, TARGET = 0xdc1e1e, WINDOW = 0x1ea03c;
const LIVE_FRAMES = 1500;
const $ = (id) => document.getElementById(id);

const view = $('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.shadowMap.enabled = true;
view.appendChild(renderer.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color(0xf6f7fa);
const camera = new THREE.PerspectiveCamera(40, 1, 0.05, 200);
camera.up.set(0, 0, 1);
camera.position.set(1.6, -3.6, 1.5);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0, 0.75);
controls.update();

scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a80, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
sun.position.set(2, -3, 6);
sun.castShadow = true;
sun.shadow.mapSize.set(2048, 2048);
Object.assign(sun.shadow.camera, { left: -3, right: 3, top: 3, bottom: -3, near: 0.5, far: 20 });
scene.add(sun, sun.target);

const floor = new THREE.Mesh(
  new THREE.PlaneGeometry(60, 60),
  // Pushed back in depth so that the grid lines on it always show.
  new THREE.MeshStandardMaterial({
    color: 0xdedcd4, roughness: 1, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1,
  }),
);
floor.receiveShadow = true;
scene.add(floor);
// Lines unlit, so darker than the lit floor: 0.5 m squares.
const grid = new THREE.GridHelper(60, 120, 0x8a8880, 0xa9a79f);
grid.rotation.x = Math.PI / 2;
grid.position.z = 0.001;
scene.add(grid);

function primitiveMesh(p, material) {
  let g;
  if (p.kind === 'box') g = new THREE.BoxGeometry(p.size[0], p.size[1], p.size[2]);
  else if (p.kind === 'sphere') g = new THREE.SphereGeometry(p.size[0], 16, 12);
  else if (p.kind === 'capsule') g = new THREE.CapsuleGeometry(p.size[0], p.size[1], 6, 14);
  else g = new THREE.CylinderGeometry(p.size[0], p.size[0], p.size[1], 16);
  // three's capsules and cylinders run along y; the URDF's along z.
  if (p.kind === 'capsule' || p.kind === 'cylinder') g.rotateX(Math.PI / 2);
  const m = new THREE.Mesh(g, material);
  m.position.set(p.pos[0], p.pos[1], p.pos[2]);
  m.quaternion.set(p.quat[0], p.quat[1], p.quat[2], p.quat[3]);
  return m;
}

function body(sceneDef, material, shadows) {
  const links = sceneDef.links.map((l) => {
    const o = new THREE.Object3D();
    for (const p of l.prims) {
      const m = primitiveMesh(p, material);
      m.castShadow = shadows;
      o.add(m);
    }
    scene.add(o);
    return o;
  });
  return links;
}

function dots(n, color, radius) {
  const mesh = new THREE.InstancedMesh(
    new THREE.SphereGeometry(radius, 10, 8),
    // Drawn over the bodies: a target inside a limb still shows.
    new THREE.MeshBasicMaterial({ color, depthTest: false, transparent: true, opacity: 0.9 }),
    Math.max(n, 1),
  );
  mesh.renderOrder = 10;
  // Its bounding sphere would be that of the first (empty) frame: never cull it.
  mesh.frustumCulled = false;
  mesh.count = 0;
  scene.add(mesh);
  return mesh;
}

function pose(links, poses) {
  for (let i = 0; i < links.length && i < poses.length; i++) {
    const p = poses[i];
    links[i].position.set(p[0], p[1], p[2]);
    links[i].quaternion.set(p[3], p[4], p[5], p[6]);
  }
}

const m4 = new THREE.Matrix4();
function place(mesh, points) {
  mesh.count = Math.min(points.length, mesh.instanceMatrix.count);
  for (let i = 0; i < mesh.count; i++) {
    m4.makeTranslation(points[i][0], points[i][1], points[i][2]);
    mesh.setMatrixAt(i, m4);
  }
  mesh.instanceMatrix.needsUpdate = true;
}

const state = {
  scene: null, info: null, clip: 0, frames: [], shown: -1, position: 0, playing: true,
  speed: 1, streaming: false, source: null, error: null, startAt: null,
};
let robot = [], ghost = [], targets = null, windowDots = null;

function fmt(v, d) { return Number.isFinite(v) ? v.toFixed(d) : String(v); }

function overlay(f) {
  const c = state.info.clips[state.clip];
  const lines = [
    `${state.info.title}`,
    `clip ${c ? c.name : state.clip}   frame ${f.step} / ${state.frames.length - 1}${state.streaming ? ' (streaming)' : ''}`,
    `reference frame t = ${f.ref_frame} / ${f.clip_frames - 1}`,
    `E_mpkpe ${fmt(f.errors[0], 1)} mm   E_mpjpe ${fmt(f.errors[1], 3)} rad`,
    `root error ${fmt(f.errors[2], 0)} mm   E_vel ${fmt(f.errors[3], 2)} m/s`,
    `reward ${fmt(f.reward, 3)}`,
  ];
  state.scene.term_names.forEach((n, i) => lines.push(`  ${n.padEnd(14)} ${fmt(f.terms[i], 3)}`));
  $('overlay').textContent = lines.join('\n');
  if (f.ended) {
    const e = document.createElement('div');
    e.id = 'ended';
    e.textContent = `rollout ended: ${f.ended}`;
    $('overlay').appendChild(e);
  }
}

function show(i) {
  if (!state.frames.length) return;
  i = Math.max(0, Math.min(state.frames.length - 1, i));
  const f = state.frames[i];
  pose(robot, f.robot);
  pose(ghost, f.ghost);
  place(targets, f.targets);
  place(windowDots, f.window);
  if ($('follow').checked) {
    const r = f.robot[0];
    const d = new THREE.Vector3(r[0], r[1], 0.75).sub(controls.target);
    controls.target.add(d);
    camera.position.add(d);
    sun.position.set(r[0] + 2, r[1] - 3, 6);
    sun.target.position.set(r[0], r[1], 0);
  }
  state.shown = i;
  $('scrub').max = String(state.frames.length - 1);
  $('scrub').value = String(i);
  $('counter').textContent = `${i} / ${state.frames.length - 1}`;
  document.body.dataset.frame = String(i);
  overlay(f);
}

function open(clip) {
  if (state.source) state.source.close();
  state.clip = clip;
  state.frames = [];
  state.position = 0;
  state.shown = -1;
  state.streaming = true;
  state.error = null;
  const es = new EventSource(`/api/stream/${clip}`);
  state.source = es;
  es.addEventListener('frame', (e) => {
    const f = JSON.parse(e.data);
    if (state.info.source === 'live') {
      // A live stream never ends: keep its last 30 s.
      state.frames.push(f);
      if (state.frames.length > LIVE_FRAMES) { state.frames.shift(); if (!state.playing) show(state.shown - 1); }
    } else if (f.step < state.frames.length) state.frames[f.step] = f; else state.frames.push(f);
    if (state.shown < 0) show(0);
    if (state.startAt !== null && f.step === state.startAt) { api.pause(); api.seek(f.step); state.startAt = null; }
  });
  es.addEventListener('end', () => { state.streaming = false; es.close(); if (state.shown >= 0) show(state.shown); });
  es.addEventListener('failure', (e) => { state.error = e.data; state.streaming = false; es.close(); $('overlay').textContent = `error: ${e.data}`; });
}

// A live job's "clips" are its actors, heard one after another: the selector follows.
async function refreshActors() {
  const info = await fetch('/api/clips').then((r) => r.json());
  const sel = $('clip');
  for (const c of info.clips) {
    let o = sel.querySelector(`option[value="${c.index}"]`);
    if (!o) { o = document.createElement('option'); o.value = String(c.index); sel.appendChild(o); }
    o.textContent = c.name;
  }
  state.info.clips = info.clips;
}

function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h, false);
  renderer.domElement.style.width = w + 'px';
  renderer.domElement.style.height = h + 'px';
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}

let last = performance.now();
function tick(now) {
  const dt = Math.min(0.1, (now - last) / 1000);
  last = now;
  if (state.playing && state.frames.length) {
    const end = state.frames.length - 1;
    state.position = Math.min(end, state.position + dt * state.info.fps * state.speed);
    if (state.position >= end && !state.streaming && state.info.source !== 'live') state.position = end;
    if (state.info.source === 'live') state.position = end;
    if (Math.floor(state.position) !== state.shown) show(Math.floor(state.position));
  }
  controls.update();
  renderer.render(scene, camera);
  requestAnimationFrame(tick);
}

async function main() {
  const [sceneDef, info] = await Promise.all([
    fetch('/api/scene').then((r) => r.json()),
    fetch('/api/clips').then((r) => r.json()),
  ]);
  state.scene = sceneDef;
  state.info = info;
  document.title = `VMS viewer: ${info.title}`;
  robot = body(sceneDef, new THREE.MeshStandardMaterial({ color: ROBOT, roughness: 0.6 }), true);
  ghost = body(sceneDef, new THREE.MeshStandardMaterial({
    color: GHOST, transparent: true, opacity: 0.45, depthWrite: false, roughness: 0.8,
  }), false);
  const k = sceneDef.keybodies.length;
  targets = dots(k, TARGET, 0.025);
  windowDots = dots(k * 32, WINDOW, 0.012);
  for (const c of info.clips) {
    const o = document.createElement('option');
    o.value = String(c.index);
    o.textContent = info.source === 'live' ? c.name : `${c.name} (${c.frames} frames)`;
    $('clip').appendChild(o);
  }
  $('clip').addEventListener('change', (e) => open(Number(e.target.value)));
  if (info.source === 'live') setInterval(refreshActors, 2000);
  $('play').addEventListener('click', () => (state.playing ? api.pause() : api.play()));
  $('speed').addEventListener('change', (e) => { state.speed = Number(e.target.value); });
  $('scrub').addEventListener('input', (e) => api.seek(Number(e.target.value)));
  window.addEventListener('resize', resize);
  resize();
  const q = new URLSearchParams(location.search);
  // ?frame=N opens paused at step N (as soon as it arrives); ?paused opens paused at step 0.
  state.startAt = q.get('frame') !== null ? Number(q.get('frame')) : null;
  if (q.get('paused') !== null || state.startAt !== null) api.pause();
  const first = Number(q.get('clip') || 0);
  $('clip').value = String(first);
  open(first);
  requestAnimationFrame(tick);
}

const api = {
  get frame() { return state.shown; },
  get frames() { return state.frames.length; },
  get streaming() { return state.streaming; },
  get playing() { return state.playing; },
  get error() { return state.error; },
  pause() { state.playing = false; $('play').textContent = 'play'; },
  play() { state.playing = true; $('play').textContent = 'pause'; },
  seek(i) { state.position = i; show(i); },
  open(clip) { $('clip').value = String(clip); open(clip); },
};
window.vms = api;
main().catch((e) => { $('overlay').textContent = `error: ${e}`; });
