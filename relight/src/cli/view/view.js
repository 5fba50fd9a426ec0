// relight view: the page. It asks the server for one PNG frame per panel whenever a control or the rotation
// changes, at most one request in flight per panel (the latest settings win), and shows each frame's time and
// terms. `window.relightView.status()` reports what each panel shows and `frameBytes(i)` the PNG it displays,
// for tests.
"use strict";

const state = { rotate: 0, coeffs: 100, select: "area", sampling: "area", exposure: 0, env: 0 };
const panels = [];
let loaded = false;
const $ = (id) => document.getElementById(id);

function showError(message) {
  const e = $("error");
  e.textContent = message;
  e.hidden = !message;
}

// The frame URL of panel `i` under the current settings; `rotate` is the number the page shows.
function frameUrl(i) {
  const q = new URLSearchParams({
    panel: String(i), env: String(state.env), rotate: String(state.rotate), coeffs: String(state.coeffs),
    select: state.select, sampling: state.sampling, exposure: String(state.exposure),
  });
  return "/frame.png?" + q.toString();
}

function ms(headers, name) {
  const v = headers.get("x-relight-" + name + "-ms");
  return v === null ? "?" : Number(v).toFixed(2);
}

function request(p) {
  const url = frameUrl(p.index);
  if (p.inflight) { return; }
  if (url === p.requested) { return; }
  p.inflight = true;
  p.requested = url;
  p.status = "loading";
  fetch(url).then(async (r) => {
    if (!r.ok) {
      throw new Error(`frame failed (HTTP ${r.status}): ${await r.text()}`);
    }
    const blob = await r.blob();
    const objectUrl = URL.createObjectURL(blob);
    await new Promise((ok, fail) => {
      p.img.onload = ok;
      p.img.onerror = () => fail(new Error("the frame is not a picture"));
      p.img.src = objectUrl;
    });
    if (p.objectUrl) { URL.revokeObjectURL(p.objectUrl); }
    p.objectUrl = objectUrl;
    p.blob = blob;
    p.shown = url;
    p.frames += 1;
    p.status = "ok";
    p.errorText = "";
    p.error.hidden = true;
    const h = r.headers;
    p.stats.textContent = `${h.get("x-relight-terms")} of ${h.get("x-relight-lightmaps")} terms · frame ` +
      `${ms(h, "frame")} ms (projection ${ms(h, "projection")}, selection ${ms(h, "selection")}, render ` +
      `${ms(h, "render")}) · PNG ${ms(h, "encode")} ms`;
    p.note.textContent = h.get("x-relight-note") || "";
  }).catch((e) => {
    p.status = "error";
    p.errorText = e.message;
    p.error.textContent = e.message;
    p.error.hidden = false;
    console.error(e);
  }).finally(() => {
    p.inflight = false;
    // Settings that changed while this frame was on its way.
    request(p);
  });
}

// Brute force and the error heat map of the still frame each panel shows (`--iai`); any change of the
// settings hides them, since they belong to one frame.
function hideReferences() {
  for (const p of panels) {
    p.reference.box.hidden = true;
    p.reference.status = "none";
    p.reference.seq += 1;
  }
}

async function showReference(p) {
  const r = p.reference;
  const seq = ++r.seq;
  const query = frameUrl(p.index).slice("/frame.png".length);
  r.status = "loading";
  r.box.hidden = false;
  r.caption.textContent = "brute force over every light…";
  r.brute.removeAttribute("src");
  r.error.removeAttribute("src");
  try {
    const get = async (path) => {
      const reply = await fetch(path + query);
      if (!reply.ok) { throw new Error(`HTTP ${reply.status}: ${await reply.text()}`); }
      return reply;
    };
    const brute = await get("/brute.png");
    const heat = await get("/error.png");
    if (seq !== r.seq) { return; }
    r.brute.src = URL.createObjectURL(await brute.blob());
    r.error.src = URL.createObjectURL(await heat.blob());
    r.value = heat.headers.get("x-relight-error");
    r.caption.textContent = `left: brute force (${Number(brute.headers.get("x-relight-brute-ms")).toFixed(1)} ms); ` +
      `right: |error| / RMS, log scale 10⁻⁴ (black) to 1 (yellow); relative L2 error ${r.value}`;
    r.status = "ok";
  } catch (e) {
    if (seq !== r.seq) { return; }
    r.status = "error";
    r.caption.textContent = e.message;
    console.error(e);
  }
}

function update() {
  hideReferences();
  $("rotate-out").textContent = String(state.rotate) + "°";
  $("exposure-out").textContent = (state.exposure > 0 ? "+" : "") + state.exposure + " EV";
  for (const p of panels) { request(p); }
}

function makePanel(info) {
  const fig = document.createElement("figure");
  fig.className = "panel";
  const cap = document.createElement("figcaption");
  const label = document.createElement("span");
  label.className = "label";
  label.textContent = info.label;
  const file = document.createElement("span");
  file.className = "file";
  file.textContent = info.file;
  const basis = document.createElement("span");
  basis.className = "basis";
  basis.textContent = `${info.basis}, M = ${info.lightmaps}, ${info.width}×${info.height}`;
  cap.append(label, file, basis);
  const img = document.createElement("img");
  img.className = "frame";
  img.alt = `${info.label} frame`;
  img.draggable = false;
  img.width = Math.max(384, info.width);
  img.style.width = img.width + "px";
  fig.style.width = img.width + "px";
  const stats = document.createElement("div");
  stats.className = "stats";
  const note = document.createElement("div");
  note.className = "note";
  const error = document.createElement("div");
  error.className = "panel-error";
  error.setAttribute("role", "alert");
  error.hidden = true;
  const box = document.createElement("div");
  box.className = "reference";
  box.hidden = true;
  const pictures = document.createElement("div");
  pictures.className = "pictures";
  const bruteImg = document.createElement("img");
  bruteImg.alt = "brute force";
  const errorImg = document.createElement("img");
  errorImg.alt = "error heat map";
  pictures.append(bruteImg, errorImg);
  const caption = document.createElement("div");
  caption.className = "caption";
  box.append(pictures, caption);
  fig.append(cap, img, stats, note, error, box);
  $("panels").append(fig);
  const p = {
    index: info.index, img, stats, note, error, inflight: false, requested: null, shown: null, frames: 0,
    status: "idle", errorText: "",
    reference: { box, brute: bruteImg, error: errorImg, caption, status: "none", value: null, seq: 0 },
  };
  img.addEventListener("mousedown", (e) => startDrag(e, p));
  return p;
}

// Dragging: half a degree per pixel, the angle kept to a tenth of a degree so the page shows exactly the
// number it sends.
let drag = null;
function startDrag(e, p) {
  if (e.button !== 0) { return; }
  e.preventDefault();
  drag = { x: e.clientX, rotate: state.rotate, img: p.img };
  p.img.classList.add("dragging");
}
window.addEventListener("mousemove", (e) => {
  if (!drag) { return; }
  const r = Math.round((drag.rotate + (e.clientX - drag.x) * 0.5) * 10) / 10;
  if (r !== state.rotate) {
    state.rotate = r;
    update();
  }
});
window.addEventListener("mouseup", () => {
  if (drag) { drag.img.classList.remove("dragging"); }
  drag = null;
});

function bindControls(scene) {
  const maxTerms = Math.max(...scene.panels.map((p) => p.lightmaps));
  const coeffs = $("coeffs");
  const coeffsNumber = $("coeffs-number");
  coeffs.max = String(maxTerms);
  coeffsNumber.max = String(maxTerms);
  const setCoeffs = (v) => {
    const n = Math.max(1, Math.round(Number(v)) || 1);
    state.coeffs = n;
    coeffs.value = String(n);
    coeffsNumber.value = String(n);
    update();
  };
  coeffs.addEventListener("input", () => setCoeffs(coeffs.value));
  coeffsNumber.addEventListener("change", () => setCoeffs(coeffsNumber.value));
  for (const id of ["select", "sampling"]) {
    $(id).value = state[id];
    $(id).addEventListener("change", () => { state[id] = $(id).value; update(); });
  }
  const exposure = $("exposure");
  exposure.value = String(state.exposure);
  exposure.addEventListener("input", () => { state.exposure = Number(exposure.value); update(); });
  const env = $("env");
  for (const e of scene.envs) {
    const o = document.createElement("option");
    o.value = String(e.index);
    o.textContent = e.file;
    env.append(o);
  }
  env.addEventListener("change", () => { state.env = Number(env.value); update(); });
  $("reset").addEventListener("click", () => { state.rotate = 0; update(); });
  $("brute").hidden = !scene.brute;
  $("brute").addEventListener("click", () => {
    for (const p of panels) {
      if (p.status === "ok") { showReference(p); }
    }
  });
  coeffs.value = String(state.coeffs);
  coeffsNumber.value = String(state.coeffs);
}

async function start() {
  try {
    const r = await fetch("/api/scene");
    if (!r.ok) { throw new Error(`HTTP ${r.status}: ${await r.text()}`); }
    const scene = await r.json();
    Object.assign(state, scene.defaults);
    bindControls(scene);
    for (const info of scene.panels) { panels.push(makePanel(info)); }
    loaded = true;
    update();
  } catch (e) {
    showError("cannot load the scene: " + e.message);
  }
}

// The PNG file panel `i` displays, as base64.
async function frameBytes(i) {
  const b = new Uint8Array(await panels[i].blob.arrayBuffer());
  let s = "";
  for (const x of b) { s += String.fromCharCode(x); }
  return btoa(s);
}

window.relightView = {
  state,
  frameBytes,
  loaded: () => loaded,
  status: () => panels.map((p) => ({
    status: p.status, inflight: p.inflight, shown: p.shown, requested: p.requested, frames: p.frames,
    error: p.errorText, reference: p.reference.status, referenceError: p.reference.value,
    referenceText: p.reference.caption.textContent,
  })),
};

start();
