// fx studio's page: controls built from the preset's parameter model, a WebSocket that sends each
// change and receives the frames as they are drawn, and a player that loops them.
"use strict";

const DEBOUNCE_MS = 40;        // a drag sends its position once the pointer has rested this long
const HEADER_BYTES = 12;       // u32 request id, frame index, frame count (little-endian), then a JPEG
const TICK_SLACK_MS = 2;       // a display tick this much early still shows the next frame
const RUN_KEYS = ["seed", "frames", "fps"];

const $ = (id) => document.getElementById(id);
const studio = {
  presets: {},          // key -> {name, summary, frames, sections, file}
  preset: null,         // the key shown
  values: {},           // dotted name -> last good value
  run: { seed: 0, frames: 90, fps: 30 },
  controls: {},         // dotted name -> {row, set(value), kind}
  socket: null,
  nextId: 1,
  previewId: 0,         // the newest preview asked for
  doneId: 0,            // the newest preview whose every frame has arrived
  jpegs: [],            // the newest preview's frames as they came (Blobs), by frame index
  frames: [],           // those decoded so far (ImageBitmaps): the player decodes a frame as it nears it
  decoding: new Set(),  // indices being decoded
  generation: 0,        // bumped when the frames are dropped: a decode of older ones is let go
  total: 0,
  complete: false,
  playhead: 0,
  playing: true,
  lastTick: 0,
  pending: null,        // the debounce timer
  unsent: false,        // a change waits for the debounce: answers to older requests must not undo it
  timings: [],          // per preview: {id, sent, firstFrame, done} in ms of performance.now()
  lastGood: null,       // the last state the server accepted
  outputId: 0,          // the render or snapshot under way, if any
  outputKind: null,     // "render" or "snapshot": the last one asked for
  refused: {},          // name -> message: a box that still shows a refused value, until it is changed
  firstLookId: 0,       // the page's first preview of a preset: the warm effect's layout is not news to it
};
window.fxStudio = studio;  // the browser tests read timings and state here

// ---- the URL holds the state: ?preset=fireworks&seed=3&burst.count=400&burst.patterns=peony,ring

// Render's size and format, in the URL as size=640x360&format=webp when they are not the page's defaults
const OUTPUT_URL = { size: "render-size", format: "render-format" };

function outputDefault(key) {
  const box = $(OUTPUT_URL[key]);
  return box.tagName === "SELECT" ? [...box.options].find((o) => o.defaultSelected)?.value ?? box.options[0].value : box.defaultValue;
}

function readUrl() {
  const query = new URLSearchParams(location.search);
  const state = { preset: query.get("preset"), values: {}, run: {}, output: {} };
  for (const [key, text] of query) {
    if (key === "preset") continue;
    if (key in OUTPUT_URL) {
      state.output[key] = text;
      continue;
    }
    if (RUN_KEYS.includes(key)) state.run[key] = typed({ kind: key === "fps" ? "float" : "int" }, text);  // "abc" stays text: the server says what is wrong
    else state.values[key] = text;
  }
  return state;
}

function writeUrl() {
  const query = new URLSearchParams({ preset: studio.preset });
  const info = studio.presets[studio.preset];
  if (studio.run.seed !== 0) query.set("seed", studio.run.seed);
  if (studio.run.frames !== info.frames) query.set("frames", studio.run.frames);
  if (studio.run.fps !== 30) query.set("fps", studio.run.fps);
  for (const section of info.sections) {
    for (const c of section.controls) {
      const value = studio.values[c.name];
      if (JSON.stringify(value) !== JSON.stringify(c.default)) {
        query.set(c.name, Array.isArray(value) ? value.join(",") : String(value));
      }
    }
  }
  for (const [key, id] of Object.entries(OUTPUT_URL)) {
    const value = $(id).value.trim();
    if (value !== outputDefault(key)) query.set(key, value);
  }
  history.replaceState(null, "", "?" + query.toString());
}

// a value typed or read from the URL, as the model's kind: numbers when they parse, else the text
// (the server then says what is wrong with it, as the command line would)
function typed(control, text) {
  if (control.kind === "choices") return Array.isArray(text) ? text : String(text).split(",").filter((s) => s);
  if (control.kind === "int" || control.kind === "float") {
    const trimmed = String(text).trim();
    // JSON has no Infinity or NaN (it would send null): those stay text, and the model says what is wrong
    if (trimmed !== "" && Number.isFinite(Number(trimmed))) return Number(trimmed);
    return trimmed;
  }
  return String(text);
}

// ---- controls

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (key === "class") node.className = value;
    else if (key === "text") node.textContent = value;
    else node.setAttribute(key, value);
  }
  for (const child of children) node.append(child);
  return node;
}

function sliderPosition(c, value) {
  if (!c.log) return value;
  if (c.zero && value < c.min) return 0;  // the first position of a "zero" slider is 0
  return (1000 * Math.log(value / c.min)) / Math.log(c.max / c.min);
}

function sliderValue(c, position) {
  if (c.zero && Number(position) === 0) return 0;
  const value = c.log ? c.min * Math.pow(c.max / c.min, position / 1000) : Number(position);
  if (c.kind === "int") return Math.round(value);
  if (c.log) return Number(value.toPrecision(3));  // three significant digits at every scale
  const digits = Math.max(0, -Math.floor(Math.log10(c.step)) + 1);
  return Number(value.toFixed(Math.min(digits, 8)));
}

function numberControl(c, inputs) {
  const slider = el("input", { type: "range", "aria-label": c.name + " slider" });
  if (c.log) Object.assign(slider, { min: 0, max: 1000, step: 1 });
  else Object.assign(slider, { min: c.min, max: c.max, step: c.step });
  // a text box, not type=number: whatever is typed reaches the model, which says what is wrong with it
  const box = el("input", { type: "text", class: "value", inputmode: "decimal", "aria-label": c.name, spellcheck: "false" });
  const set = (value) => {
    box.value = value;
    if (typeof value === "number") slider.value = sliderPosition(c, Math.min(Math.max(value, c.min), c.max));
  };
  slider.addEventListener("input", () => {
    const value = sliderValue(c, slider.value);
    box.value = value;
    changed(c.name, value, true);
  });
  if (c.kind === "int") {  // arrow keys step the value by one, whatever the slider's scale
    slider.addEventListener("keydown", (event) => {
      const step = { ArrowRight: 1, ArrowUp: 1, ArrowLeft: -1, ArrowDown: -1 }[event.key];
      if (!step) return;
      event.preventDefault();
      const current = typeof studio.values[c.name] === "number" ? studio.values[c.name] : c.default;
      const value = Math.min(Math.max(current + step, c.min), c.max);
      set(value);
      changed(c.name, value, true);
    });
  }
  box.addEventListener("change", () => {
    const value = typed(c, box.value);
    set(value);
    changed(c.name, value, false);
  });
  inputs.append(slider, box);
  return set;
}

function choiceControl(c, inputs) {
  const select = el("select", { "aria-label": c.name });
  for (const choice of c.choices) select.append(el("option", { value: choice, text: choice }));
  select.addEventListener("change", () => changed(c.name, select.value, false));
  inputs.append(select);
  return (value) => { select.value = value; };
}

function choicesControl(c, inputs) {
  const group = el("div", { class: "choices", role: "group", "aria-label": c.name });
  const boxes = c.choices.map((choice) => {
    const box = el("input", { type: "checkbox", value: choice });
    box.addEventListener("change", () => changed(c.name, boxes.filter((b) => b.checked).map((b) => b.value), false));
    group.append(el("label", {}, box, choice));
    return box;
  });
  inputs.append(group);
  return (value) => { for (const box of boxes) box.checked = value.includes(box.value); };
}

function textControl(c, inputs) {
  const box = el("input", { type: "text", "aria-label": c.name });
  box.addEventListener("change", () => changed(c.name, box.value, false));
  inputs.append(box);
  return (value) => { box.value = value; };
}

const BUILDERS = { int: numberControl, float: numberControl, choice: choiceControl, choices: choicesControl, text: textControl };

function buildControls(info) {
  const root = $("sections");
  root.replaceChildren();
  studio.controls = {};
  for (const section of info.sections) {
    const group = el("details", { class: "group", open: "" }, el("summary", {}, el("h2", { text: section.name })));
    for (const c of section.controls) {
      const label = el("label", { title: `${c.name}: ${c.help} (double-click: back to ${c.default})` }, c.label);
      if (c.unit) label.append(el("span", { class: "unit", text: c.unit }));
      if (c.layout) label.append(el("span", { class: "layout-mark", text: "◆", title: "sets the layout: a change rebuilds the pools" }));
      const inputs = el("div", { class: "inputs" });
      const row = el("div", { class: "row", "data-name": c.name }, label, inputs);
      const set = BUILDERS[c.kind](c, inputs);
      row.append(el("p", { class: "help", text: c.range ? `${c.help} · ${c.range}` : c.help }));
      row.append(el("p", { class: "error", role: "alert" }));
      group.append(row);
      studio.controls[c.name] = { row, set, control: c };
      label.addEventListener("dblclick", () => {
        set(c.default);
        changed(c.name, c.default, false);
      });
    }
    root.append(group);
  }
  for (const key of RUN_KEYS) {
    studio.controls[key] = { row: document.querySelector(`.row[data-name="${key}"]`), set: (v) => { $(key).value = v; } };
  }
}

function showValues() {
  for (const [name, value] of Object.entries(studio.values)) studio.controls[name]?.set(value);
  for (const key of RUN_KEYS) if (typeof studio.run[key] === "number") $(key).value = studio.run[key];  // text: refused
  markChanged();
}

function markChanged() {  // a value off its default is marked, as the command line's --set shows it
  for (const { row, control } of Object.values(studio.controls)) {
    if (!control) continue;
    row.classList.toggle("changed", JSON.stringify(studio.values[control.name]) !== JSON.stringify(control.default));
    if (control.applies_when) {  // read only while another parameter has a value (one solver's springs)
      const [name, value] = control.applies_when;
      const idle = studio.values[name] !== value;
      row.classList.toggle("inactive", idle);
      row.title = idle ? `not used: applies when ${name} = ${value}` : "";
    }
  }
}

function addNote(line) {  // what a link had that the page could not take: a line each, until the next change
  studio.note = studio.note ? `${studio.note}\n${line}` : line;
}

function clearErrors() {
  for (const { row } of Object.values(studio.controls)) {
    row.classList.remove("invalid");
    row.querySelector(".error").textContent = "";
  }
  $("output-error").textContent = "";
  // a broken effect file stays said until it loads again; a bad link's value until the next change
  const standing = studio.fileError || studio.note;
  $("problem").textContent = standing || "";
  $("problem").hidden = !standing;
}

const OUTPUT_KEYS = ["size", "format", "frame"];

function showError(key, message) {
  const target = studio.controls[key];
  if (OUTPUT_KEYS.includes(key)) {
    $("output-error").textContent = message;
  } else if (target) {
    target.row.classList.add("invalid");
    target.row.querySelector(".error").textContent = message;
    target.row.closest("details")?.setAttribute("open", "");
  } else {
    $("problem").textContent = message;
    $("problem").hidden = false;
  }
}

// ---- changes

function changed(name, value, dragging) {
  studio.note = null;
  delete studio.refused[name];  // changed again: the answer to it says whether it is still refused
  if (RUN_KEYS.includes(name)) studio.run[name] = value;
  else studio.values[name] = value;
  clearTimeout(studio.pending);
  studio.unsent = dragging;
  if (dragging) studio.pending = setTimeout(preview, DEBOUNCE_MS);
  else preview();
}

// an answer to a preview older than the newest sent, or one that came while a change waits to be
// sent: the page's values are newer than its, so it must not set them back (the newer one answers)
function stale(m) {
  return studio.unsent || m.id < studio.previewId;  // a render's or snapshot's answers carry the same values
}

function request(type, extra = {}) {
  return {
    type, id: studio.nextId++, preset: studio.preset, values: studio.values,
    seed: studio.run.seed, frames: studio.run.frames, fps: studio.run.fps, ...extra,
  };
}

function send(message) {
  if (studio.socket?.readyState !== WebSocket.OPEN) return false;
  studio.socket.send(JSON.stringify(message));
  return true;
}

function preview() {
  studio.unsent = false;
  showFps();  // paused, the label follows a new fps even before its first frame arrives
  const message = request("preview", { size: [320, 240] });
  studio.previewId = message.id;
  if (!send(message)) return;
  studio.timings.push({ id: message.id, sent: performance.now(), firstFrame: null, done: null });
  if (studio.timings.length > 200) studio.timings.shift();
  $("status").textContent = studio.outputId ? "waiting for the render to finish…" : "drawing…";
}

function timing(id) {
  return studio.timings.find((t) => t.id === id);
}

// ---- messages from the server

const handlers = {
  checked(m) {
    if (stale(m)) return;
    for (const { row, set, control } of Object.values(studio.controls)) {
      const kept = control && control.name in studio.refused;  // what was typed stays until it is put right
      if (control && !kept && row.classList.contains("invalid")) set(m.values[control.name]);  // back to what is in use
    }
    clearErrors();
    for (const [name, message] of Object.entries(studio.refused)) showError(name, message);
    studio.lastGood = { values: m.values, run: { ...studio.run } };
    studio.values = { ...m.values };
    studio.command = m.command;
    showCommand();
    $("toml").textContent = m.toml;
    markChanged();
    writeUrl();
  },
  invalid(m) {
    if (m.id === studio.outputId) {
      showError(m.key, m.message);
      if (!OUTPUT_KEYS.includes(m.key)) notMade(studio.outputKind, m.message);  // said by the button too
      $("written").textContent = "";  // no longer waiting for the engine
      return busy(false);
    }
    if (stale(m)) return;
    showError(m.key, m.message);
    if (studio.lastGood) {  // the preview keeps the last good state; the control keeps what was typed
      if (studio.controls[m.key]) studio.refused[m.key] = m.message;
      studio.values = { ...studio.lastGood.values };
      if (RUN_KEYS.includes(m.key)) studio.run[m.key] = studio.lastGood.run[m.key];
      $("status").textContent = "not rendered: " + m.message;
      return;
    }
    // nothing good yet (a link with a bad value): that value goes back to its default, and the rest renders
    const control = studio.controls[m.key]?.control;
    const info = studio.presets[studio.preset];
    if (control) studio.values[m.key] = control.default;
    else if (RUN_KEYS.includes(m.key)) studio.run[m.key] = { seed: 0, frames: info.frames, fps: 30 }[m.key];
    else if (m.key in studio.values) delete studio.values[m.key];
    else return;
    addNote(`left out of the link: ${m.message}`);  // every one the link had, a line each
    showValues();
    clearErrors();
    preview();
  },
  tuned(m) {
    if (m.id !== studio.previewId) return;
    dropFrames();
    if (studio.playing) studio.playhead = 0;  // paused, the page stays on its frame and shows it when it comes
    if (m.built) notify(m.summary);
    else if (m.layout.length && m.id !== studio.firstLookId) notify(`rebuilt: ${m.layout.join(", ")} set the layout (pools made again)`);
    $("status").textContent = m.summary;
    const t = timing(m.id);
    if (t) t.summary = m.summary;  // what the re-tune did, kept with its timings (fx bench studio reads it)
  },
  done(m) {
    if (m.id !== studio.previewId) return;
    studio.complete = true;
    studio.doneId = m.id;
    const t = timing(m.id);
    if (t) t.done = performance.now();
    const wall = t ? ((t.done - t.sent) / 1000).toFixed(2) : m.seconds.toFixed(2);
    const compiled = m.kernels ? `; ${m.kernels} kernels compiled while drawing` : "";
    const first = t && t.firstFrame ? ((t.firstFrame - t.sent) / 1000).toFixed(2) : "–";
    const shortened = studio.total < studio.run.frames ? ` (the preview stops at ${studio.total} of ${studio.run.frames})` : "";
    $("status").textContent = `${studio.total} frames in ${wall} s, the first after ${first} s${compiled}${shortened}`;
    if (studio.playhead >= studio.total) {  // paused beyond a shorter preview: its last frame
      studio.playhead = studio.total - 1;
      draw(studio.playhead);
    }
  },
  error(m) {
    if (m.kind === "preview" && m.id !== studio.previewId) return;
    if (m.kind === "reload") {
      studio.fileError = m.message;
      return showError(null, m.message);
    }
    if (m.kind === "render" || m.kind === "snapshot") {
      busy(false);
      $("render-progress").hidden = true;
      $("written").textContent = "";
      return showError(OUTPUT_KEYS.includes(m.key) ? m.key : "size", m.message);
    }
    showError(m.key, m.message);
    $("status").textContent = "preview failed";
  },
  cancelled() {
    busy(false);
    $("render-progress").hidden = true;
    $("written").textContent = "cancelled; nothing was written";
  },
  progress(m) {
    const bar = $("render-progress");
    bar.hidden = false;
    bar.max = m.total;
    bar.value = m.done;
    if (!studio.outputStart) studio.outputStart = performance.now();
    const elapsed = (performance.now() - studio.outputStart) / 1000;
    const left = m.done ? ` (about ${Math.ceil((elapsed * (m.total - m.done)) / m.done)} s left)` : "";
    $("written").textContent = m.stage === "encoding" ? "encoding…" : `rendering ${m.done} / ${m.total}${left}`;
  },
  written(m) {
    busy(false);
    $("output-error").textContent = "";
    $("render-progress").hidden = true;
    const line = $("written");
    line.replaceChildren(`${m.kind === "snapshot" ? "saved" : "wrote"} `);
    const link = (k) => el("a", { href: m.urls[k], download: m.paths[k].split("/").pop(), text: m.paths[k] });
    if (m.paths.length <= 2) {
      m.paths.forEach((_, k) => line.append(...(k ? [", "] : []), link(k)));
    } else {  // a PNG sequence: its first and last frame
      line.append(link(0), " … ", link(m.paths.length - 1), ` (${m.paths.length} files)`);
    }
    line.append(` in ${m.seconds.toFixed(2)} s`);
  },
  reloaded(m) {
    studio.presets[m.preset.key] = m.preset;
    const kept = {};
    for (const section of m.preset.sections) {
      for (const c of section.controls) kept[c.name] = c.name in studio.values ? studio.values[c.name] : c.default;
    }
    studio.values = kept;
    studio.fileError = null;
    studio.refused = {};  // the controls are made again, with the values in use
    buildControls(m.preset);
    showValues();
    clearErrors();
    notify("effect file reloaded");
    preview();
  },
};

function frameArrived(buffer) {
  const view = new DataView(buffer);
  const id = view.getUint32(0, true), index = view.getUint32(4, true), total = view.getUint32(8, true);
  if (id !== studio.previewId) return;
  const t = timing(id);
  if (t && t.firstFrame === null) t.firstFrame = performance.now();
  studio.total = total;
  setProperty($("scrubber"), "max", String(total - 1));
  studio.jpegs[index] = new Blob([buffer.slice(HEADER_BYTES)], { type: "image/jpeg" });
  if (index === 0 && studio.noticeUntilFrame) $("notice").hidden = true;  // "loading…" is over
  if (index === (studio.playing ? 0 : studio.playhead)) draw(index);  // the others as the player reaches
  // them: while a preview streams in faster than it plays, decoding every frame as it came was a third of
  // the browser's work (measured)
}

function dropFrames() {
  for (const bitmap of studio.frames) bitmap?.close();  // their pixels go now, not at the next collection
  studio.jpegs = [];
  studio.frames = [];
  studio.decoding.clear();
  studio.generation += 1;
  studio.total = 0;
  studio.complete = false;
}

function decode(index) {
  // the frame's bitmap, made once; draws it when done if the player is at it
  if (studio.frames[index] || studio.decoding.has(index) || !studio.jpegs[index]) return;
  const generation = studio.generation;
  studio.decoding.add(index);
  createImageBitmap(studio.jpegs[index]).then((bitmap) => {
    if (generation !== studio.generation) return bitmap.close();
    studio.decoding.delete(index);
    studio.frames[index] = bitmap;
    if (index === studio.playhead) draw(index);
  });
}

function connect() {
  const socket = new WebSocket(`ws://${location.host}/ws`);
  socket.binaryType = "arraybuffer";
  socket.onopen = () => {
    $("connection").textContent = "live";
    $("connection").className = "pill live";
    document.body.classList.remove("offline");
    busy(false);  // whatever was rendering went with the old connection
    if (studio.preset) preview();
  };
  socket.onmessage = (event) => {
    if (typeof event.data !== "string") return frameArrived(event.data);
    const message = JSON.parse(event.data);
    handlers[message.type]?.(message);
  };
  socket.onclose = () => {
    $("connection").textContent = "disconnected: is fx studio running? retrying…";
    $("connection").className = "pill lost";
    document.body.classList.add("offline");
    setTimeout(connect, 1000);
  };
  studio.socket = socket;
}

// ---- the player: loops the frames drawn so far; waits at the newest while a render streams

// a DOM write only where the value changes: an unchanged write still lays out and paints the page again
// (headless Chromium, measured: a paused page's 60 unchanged writes a second took 27 % of a core)
function setProperty(element, name, value) {
  if (element[name] !== value) element[name] = value;
}

function draw(index) {
  // the scrubber and the label follow the playhead at once (a scrub reads them back); the picture comes
  // when its frame is decoded, if it is still the one wanted
  setProperty($("scrubber"), "value", String(index));
  setProperty($("frame-label"), "textContent", `frame ${index + 1} / ${studio.total || "–"}`);
  const bitmap = studio.frames[index];
  if (!bitmap) return decode(index);
  const canvas = $("preview");
  if (canvas.width !== bitmap.width) Object.assign(canvas, { width: bitmap.width, height: bitmap.height });
  canvas.getContext("2d").drawImage(bitmap, 0, 0);
  showFps();
}

function showFps() {
  setProperty($("fps-label"), "textContent", `${studio.run.fps || 30} fps`);
}

function tick(now) {
  studio.ticking = studio.playing;  // paused, it asks for no frames: an idle page costs the browser nothing
  if (!studio.playing) return;
  requestAnimationFrame(tick);
  const interval = 1000 / (studio.run.fps || 30);
  // a frame is due one interval after the last was (the display's ticks need not divide it: 30 fps on a
  // 60 Hz display is every other tick, less a hair of float); after a stall the beat starts again
  if (!studio.jpegs.length || now - studio.lastTick < interval - TICK_SLACK_MS) return;
  studio.lastTick = now - studio.lastTick > 3 * interval ? now : studio.lastTick + interval;
  let next = studio.playhead + 1;
  if (next >= studio.total) next = studio.complete ? 0 : studio.playhead;
  if (next === studio.playhead || !studio.frames[next]) {  // waiting for the next frame to arrive or decode
    decode(next);
    studio.lastTick -= interval;  // it is still due
    return;
  }
  studio.playhead = next;
  draw(next);
  decode(next + 1 < studio.total ? next + 1 : 0);  // ready by its tick
}

function setPlaying(playing) {
  studio.playing = playing;
  if (playing && !studio.ticking) {
    studio.ticking = true;
    requestAnimationFrame(tick);
  }
  $("play").textContent = playing ? "❚❚" : "▶";
  $("play").setAttribute("aria-label", playing ? "pause" : "play");
}

// ---- outputs

function busy(on, id = 0) {
  studio.outputId = on ? id : 0;
  $("render").disabled = on;
  $("snapshot").disabled = on;
  $("cancel").hidden = !on;
}

// a notice over the preview for 4 s, or (untilFrame) until the preview's first frame arrives
function notify(text, untilFrame = false) {
  const notice = $("notice");
  notice.textContent = text;
  notice.hidden = false;
  studio.noticeUntilFrame = untilFrame;
  clearTimeout(studio.noticeTimer);
  if (untilFrame) return;  // however long the first frame takes
  studio.noticeTimer = setTimeout(() => { notice.hidden = true; }, 4000);
}

// a box still showing a refused value: Render or Snapshot would make the last good state, not what the
// page shows, so neither goes out (as when the server refuses it, whichever answer comes first)
function refusedRow() {
  return Object.values(studio.controls).find(({ row }) => row?.classList.contains("invalid"));
}

function notMade(type, message) {
  $("output-error").textContent = `not ${type === "render" ? "rendered" : "saved"}: ${message}`;
}

function output(type, extra) {
  const refused = refusedRow();
  if (refused) return notMade(type, refused.row.querySelector(".error").textContent);
  const message = request(type, extra);
  studio.outputKind = type;
  if (!send(message)) return;
  busy(true, message.id);
  studio.outputStart = null;
  $("output-error").textContent = "";
  $("written").textContent = "waiting for the engine…";
}

// the checked values' command line, with the --size and -o that Render's size and format add
function showCommand() {
  if (!studio.command) return;
  const info = studio.presets[studio.preset];
  const flags = [];
  const size = renderSize();
  if (Array.isArray(size) && size.join("x") !== info.default_size) flags.push("--size", size.join("x"));
  const path = `${info.output}.${$("render-format").value}`;
  if (path !== info.default_output) flags.push("-o", shellQuoted(path));
  // a word a span, so a line breaks between words and never inside one ("--" / "set"); the text copies as is
  const words = [studio.command, ...flags].join(" ").split(" ");
  $("command").replaceChildren(...words.flatMap((word, k) => [...(k ? [" "] : []), el("span", { class: "word", text: word })]));
}

function shellQuoted(word) {  // as Python's shlex.quote
  return /^[\w@%+=:,./-]+$/.test(word) ? word : `'${word.replace(/'/g, `'"'"'`)}'`;
}

function renderSize() {
  const match = /^\s*(\d+)\s*x\s*(\d+)\s*$/i.exec($("render-size").value);
  return match ? [Number(match[1]), Number(match[2])] : $("render-size").value;
}

async function copy(button) {
  const text = $(button.dataset.copy).textContent;
  try {
    await navigator.clipboard.writeText(text);
  } catch {
    const range = document.createRange();
    range.selectNodeContents($(button.dataset.copy));
    getSelection().removeAllRanges();
    getSelection().addRange(range);
    document.execCommand("copy");
  }
  button.textContent = "copied";
  button.classList.add("done");
  setTimeout(() => { button.textContent = "copy"; button.classList.remove("done"); }, 1200);
}

// ---- start

async function choose(key, fromUrl) {
  const response = await fetch(`/api/presets/${encodeURIComponent(key)}`);  // afresh: an effect file may have changed
  if (!response.ok) return showError(null, (await response.json()).error);
  const info = studio.presets[key] = await response.json();
  dropFrames();
  const canvas = $("preview");
  canvas.getContext("2d").clearRect(0, 0, canvas.width, canvas.height);
  $("frame-label").textContent = "frame – / –";
  notify(`loading ${info.name}…`, true);
  studio.preset = key;
  $("preset").value = key;
  $("summary").textContent = info.summary;
  buildControls(info);
  studio.values = {};
  for (const section of info.sections) for (const c of section.controls) studio.values[c.name] = c.default;
  studio.run = { seed: studio.run.seed || 0, frames: info.frames, fps: studio.run.fps || 30 };  // seed, fps: kept
  studio.lastGood = null;
  studio.refused = {};
  $("written").textContent = "";  // the last render was of another effect
  if (fromUrl) {
    for (const [name, text] of Object.entries(fromUrl.values)) {
      const control = studio.controls[name]?.control;
      studio.values[name] = control ? typed(control, text) : text;
    }
    Object.assign(studio.run, fromUrl.run);
  }
  showValues();
  clearErrors();
  preview();
  studio.firstLookId = studio.previewId;
}

async function start() {
  const list = await (await fetch("/api/presets")).json();
  for (const info of list) {
    studio.presets[info.key] = info;
    $("preset").append(el("option", { value: info.key, text: info.file ? `${info.name} (${info.key})` : info.name }));
  }
  const state = readUrl();
  const format = $("render-format");
  if (state.output.format && ![...format.options].some((o) => o.value === state.output.format)) {
    addNote(`no format ${JSON.stringify(state.output.format)} here; Render writes one of ${[...format.options].map((o) => o.value).join(", ")}`);
  } else if (state.output.format) {
    format.value = state.output.format;
  }
  if (state.output.size) $("render-size").value = state.output.size;  // a bad one is said when Render is pressed
  const key = state.preset && studio.presets[state.preset] ? state.preset : list[0].key;
  if (state.preset && key !== state.preset) {
    addNote(`no preset ${JSON.stringify(state.preset)} here; showing ${key} (the studio has: ${list.map((p) => p.key).join(", ")})`);
  }
  $("preset").addEventListener("change", () => {
    studio.note = null;
    choose($("preset").value, null);
  });
  $("seed").addEventListener("change", () => changed("seed", typed({ kind: "int" }, $("seed").value), false));
  $("frames").addEventListener("change", () => changed("frames", typed({ kind: "int" }, $("frames").value), false));
  $("fps").addEventListener("change", () => changed("fps", typed({ kind: "float" }, $("fps").value), false));
  $("new-seed").addEventListener("click", () => {
    const seed = crypto.getRandomValues(new Uint32Array(1))[0];
    $("seed").value = seed;
    changed("seed", seed, false);
  });
  $("play").addEventListener("click", () => setPlaying(!studio.playing));
  $("scrubber").addEventListener("input", () => {
    setPlaying(false);
    studio.playhead = Number($("scrubber").value);
    draw(studio.playhead);
  });
  $("render-size").addEventListener("input", () => {
    $("output-error").textContent = "";  // it said what was wrong with the size before this one
    showCommand();
  });
  $("render-size").addEventListener("change", () => studio.preset && writeUrl());
  $("render-format").addEventListener("change", () => {
    $("output-error").textContent = "";
    showCommand();
    if (studio.preset) writeUrl();
  });
  $("render").addEventListener("click", () => output("render", { size: renderSize(), format: $("render-format").value }));
  $("snapshot").addEventListener("click", () => output("snapshot", { frame: studio.playhead + 1 }));
  $("cancel").addEventListener("click", () => send({ type: "cancel", id: studio.outputId }));
  document.addEventListener("keydown", (event) => {  // space plays and pauses, arrows step, outside the boxes
    if (event.target.closest("input, select, textarea, button")) return;
    if (event.key === " ") {
      event.preventDefault();
      setPlaying(!studio.playing);
    } else if ((event.key === "ArrowRight" || event.key === "ArrowLeft") && studio.jpegs.length) {
      setPlaying(false);
      const step = event.key === "ArrowRight" ? 1 : -1;
      studio.playhead = Math.min(Math.max(studio.playhead + step, 0), studio.jpegs.length - 1);
      draw(studio.playhead);
    }
  });
  for (const button of document.querySelectorAll(".copy")) button.addEventListener("click", () => copy(button));
  connect();
  await choose(key, state.preset === key ? state : null);
  setPlaying(studio.playing);
}

start();
