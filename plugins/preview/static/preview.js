// The facegraph preview page: one WebSocket to the server that served it (same origin).
// Server -> page: JSON {type: hello|state|frame|stats|reply}; a frame header with jpeg: true is
// followed by one binary message, the JPEG. Page -> server: {type: "neutral"},
// {type: "mapper", index: N} (an index into the offered list: the page never sends a path) and
// {type: "calibrate", action: "start" | "cancel"} (the calibration routine; its progress comes in
// each state's `calibration`).
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

const MAX_BARS = 256;
const $ = (id) => document.getElementById(id);
const view = { frames: 0, states: 0, rigReady: false, rigError: null, last: null, hello: null };
window.facegraphPreview = view;   // what a test (or a curious user) can read

// --- 3D rig ---------------------------------------------------------------------------------
const rig = { renderer: null, scene: null, camera: null, meshes: [], alias: {}, pending: false, pose: null };

function setupRig(info) {
  const canvas = $("rig");
  if (!rig.renderer) {   // one renderer and scene for the page; a mapper of another rig swaps the model only
    rig.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    rig.renderer.setSize(canvas.width, canvas.height, false);
    rig.scene = new THREE.Scene();
    rig.scene.background = new THREE.Color(0x3a3c42);
    rig.scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 1.6));
    const light = new THREE.DirectionalLight(0xffffff, 1.8);
    light.position.set(0.3, 0.5, 1);
    rig.scene.add(light);
    rig.camera = new THREE.PerspectiveCamera(30, canvas.width / canvas.height, 0.01, 1000);
  }
  if (view.rigName === info.name) return;
  view.rigName = info.name;
  view.rigReady = false;
  canvas.dataset.ready = "false";
  $("rig-name").textContent = info.name;
  if (rig.pivot) {   // the previous rig: out of the scene, its GPU buffers freed
    rig.scene.remove(rig.pivot);
    rig.pivot.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      for (const m of [].concat(o.material || [])) m.dispose();
    });
    rig.pivot = null;
  }
  rig.meshes = [];
  rig.alias = info.alias || {};
  new GLTFLoader().load(info.url, (gltf) => {
    if (view.rigName !== info.name) return;   // another rig was asked for meanwhile
    rig.root = gltf.scene;
    gltf.scene.traverse((o) => { if (o.isMesh && o.morphTargetDictionary) rig.meshes.push(o); });
    const box = new THREE.Box3().setFromObject(gltf.scene);
    const size = box.getSize(new THREE.Vector3()), centre = box.getCenter(new THREE.Vector3());
    gltf.scene.position.sub(centre);           // turn about the face's centre
    rig.pivot = new THREE.Group();
    rig.pivot.add(gltf.scene);
    rig.scene.add(rig.pivot);
    const distance = 1.15 * Math.max(size.x, size.y) / (2 * Math.tan(THREE.MathUtils.degToRad(15)));
    rig.camera.position.set(0, 0, distance + size.z / 2);
    rig.camera.lookAt(0, 0, 0);
    view.rigReady = true;
    canvas.dataset.ready = "true";
    if (view.last) applyWeights(view.last);
    draw();
  }, undefined, (err) => { view.rigError = String(err); $("rig-name").textContent = "(rig failed: " + err + ")"; });
}

function applyWeights(state) {
  for (const mesh of rig.meshes) {
    const dict = mesh.morphTargetDictionary, influences = mesh.morphTargetInfluences;
    influences.fill(0);
    state.names.forEach((name, i) => {
      const value = state.values[i];
      if (value === null) return;
      const own = dict[name];
      if (own !== undefined) influences[own] = value;
      else for (const shape of rig.alias[name] || []) if (dict[shape] !== undefined) influences[dict[shape]] = value;
    });
  }
  const pose = state.pose;
  if (rig.pivot) {
    const r = THREE.MathUtils.degToRad;
    rig.pivot.rotation.set(pose ? r(pose.pitch) : 0, pose ? r(pose.yaw) : 0, pose ? -r(pose.roll) : 0);
  }
  draw();
}

function draw() {   // one render per animation frame, however many states arrive
  if (!rig.renderer || rig.pending) return;
  rig.pending = true;
  requestAnimationFrame(() => { rig.pending = false; rig.renderer.render(rig.scene, rig.camera); });
}

// --- bars -----------------------------------------------------------------------------------
let barNames = null;
function buildBars(names) {
  const bars = $("bars");
  bars.textContent = "";
  names.slice(0, MAX_BARS).forEach((name) => {
    const row = document.createElement("div");
    row.className = "bar";
    row.dataset.name = name;
    row.innerHTML = '<span class="name"></span><span class="track"><span class="fill"></span></span><span class="num"></span>';
    row.querySelector(".name").textContent = name;   // names are text, never markup
    row.title = name;
    bars.appendChild(row);
  });
  if (names.length > MAX_BARS) {
    const more = document.createElement("div");
    more.textContent = `+ ${names.length - MAX_BARS} more`;
    bars.appendChild(more);
  }
  barNames = names.join("\u0000");
}

function showState(state) {
  if (state.names.join("\u0000") !== barNames) buildBars(state.names);
  const rows = $("bars").children;
  for (let i = 0; i < Math.min(state.names.length, MAX_BARS); i++) {
    const v = state.values[i], row = rows[i];
    row.dataset.value = v === null ? "nan" : v.toFixed(4);
    row.querySelector(".fill").style.width = v === null ? "0" : `${Math.max(0, Math.min(1, v)) * 100}%`;
    row.querySelector(".num").textContent = v === null ? "NaN" : v.toFixed(2);
  }
  $("seq").textContent = `seq ${state.seq}${state.face ? "" : " (no face)"}`;
  $("fps").textContent = state.fps.toFixed(1);
  $("latency").textContent = state.latency_ms === null ? "– (not a live capture)" : `${state.latency_ms.toFixed(1)} ms`;
  const p = state.pose;
  $("pose").textContent = p ? `${p.yaw.toFixed(1)}° / ${p.pitch.toFixed(1)}° / ${p.roll.toFixed(1)}°` : "–";
  view.last = state;
  view.states += 1;
  const routine = state.calibration;
  if (routine) showRoutine(routine);
  const posing = routine && (routine.phase === "countdown" || routine.phase === "hold")
    && routine.pose.length === state.names.length;
  // during the routine the rig makes the prompted pose; otherwise it follows the face
  if (rig.meshes.length) applyWeights(posing ? { names: state.names, values: routine.pose, pose: null } : state);
}

// --- calibration routine --------------------------------------------------------------------
function showRoutine(routine) {
  const panel = $("routine");
  panel.hidden = false;
  panel.dataset.phase = routine.phase;
  panel.dataset.step = String(routine.step);
  $("routine-step").textContent = `${Math.min(routine.step, routine.steps)} / ${routine.steps}`;
  const running = routine.phase === "countdown" || routine.phase === "hold";
  $("routine-prompt").textContent = running ? routine.prompt : "";
  const left = routine.left === null ? "" : ` ${routine.left.toFixed(1)} s`;
  $("routine-phase").textContent = routine.phase === "countdown" ? `get ready…${left}`
    : routine.phase === "hold" ? `hold it…${left}` : routine.phase;
  $("routine-progress").value = (routine.step - 1 + (routine.phase === "done" ? 1 : 0)) / routine.steps;
  let message = routine.message;
  if (routine.outcome) message = routine.outcome[0] === "saved" ? `saved ${routine.outcome[1]}` : routine.outcome[1];
  $("routine-message").textContent = message;
  $("routine-cancel").hidden = !running;
  $("calibrate").disabled = running;
  view.routine = routine;
}

// --- frame ----------------------------------------------------------------------------------
let frameHeader = null;
async function showFrame(header, jpeg) {
  const canvas = $("frame"), ctx = canvas.getContext("2d");
  if (canvas.width !== header.width || canvas.height !== header.height) {
    canvas.width = header.width;
    canvas.height = header.height;
  }
  if (jpeg) {
    const bitmap = await createImageBitmap(new Blob([jpeg], { type: "image/jpeg" }));
    ctx.drawImage(bitmap, 0, 0, canvas.width, canvas.height);
    bitmap.close();
  } else {
    ctx.fillStyle = "#111";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
  }
  ctx.fillStyle = "#4f4";
  for (const face of header.landmarks) {
    for (let i = 0; i + 1 < face.length; i += 2) {
      if (face[i] !== null && face[i + 1] !== null) ctx.fillRect(face[i] - 0.75, face[i + 1] - 0.75, 1.5, 1.5);
    }
  }
  view.frames += 1;
  canvas.dataset.count = String(view.frames);
  canvas.dataset.seq = String(header.seq);
}

// --- connection -----------------------------------------------------------------------------
function reply(message) {
  $("reply").textContent = message.text;
  $("reply").dataset.ok = String(message.ok);
  if (message.rig) setupRig(message.rig);   // the loaded mapper drives another rig
}

function hello(message) {
  view.hello = message;
  $("node").textContent = `(${message.node})`;
  if (message.rig) setupRig(message.rig);
  else $("rig-name").textContent = "(no rig configured)";
  $("neutral").hidden = !message.neutral;
  $("calibrate").hidden = !message.calibration;
  if (message.mappers.length) {
    $("mapper-controls").hidden = false;
    const select = $("mapper");
    message.mappers.forEach((path, i) => {
      const option = document.createElement("option");
      option.value = String(i);
      option.textContent = path;
      select.appendChild(option);
    });
  }
}

function connect() {
  const socket = new WebSocket(`ws://${location.host}/ws`);
  socket.binaryType = "arraybuffer";
  const status = $("status");
  socket.onopen = () => { status.textContent = "live"; status.dataset.state = "open"; };
  socket.onclose = () => { status.textContent = "disconnected (graph stopped?)"; status.dataset.state = "closed"; };
  socket.onmessage = (event) => {
    if (typeof event.data !== "string") {
      if (frameHeader) showFrame(frameHeader, event.data);
      frameHeader = null;
      return;
    }
    const message = JSON.parse(event.data);
    if (message.type === "hello") hello(message);
    else if (message.type === "state") showState(message);
    else if (message.type === "frame") {
      if (message.jpeg) frameHeader = message;
      else showFrame(message, null);
    } else if (message.type === "stats") $("dropped").textContent = String(message.dropped);
    else if (message.type === "reply") reply(message);
    else if (message.type === "rig") setupRig(message.rig);
  };
  $("neutral").onclick = () => socket.send(JSON.stringify({ type: "neutral" }));
  $("calibrate").onclick = () => socket.send(JSON.stringify({ type: "calibrate", action: "start" }));
  $("routine-cancel").onclick = () => socket.send(JSON.stringify({ type: "calibrate", action: "cancel" }));
  $("load").onclick = () => {
    $("reply").textContent = "loading…";
    $("reply").dataset.ok = "";
    socket.send(JSON.stringify({ type: "mapper", index: Number($("mapper").value) }));
  };
  view.socket = socket;
}

connect();
