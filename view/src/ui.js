// The page's controls and read-outs (everything but the 3D view): model facts, the selected frame's
// error, the colour legend, the worst frames list, the view toggle, the timeline, the status line,
// and file picking / dropping. Each read-out also carries its exact value in a data- attribute,
// which tests/view/test_view.mjs reads.
import { errorHsl } from './errors.js';

const $ = (id) => document.getElementById(id);

export const fmtCm = (v) => `${v.toFixed(3)} cm`;

export function showStatus(message, { error = false } = {}) {
  const el = $('status');
  el.textContent = message || '';
  el.classList.toggle('error', error);
}

export function showInfo({ pairName, joints, frames, fps, mean, runtime }) {
  $('pair-name').textContent = pairName;
  $('pair-name').classList.remove('muted');
  $('joint-count').textContent = String(joints);
  $('joint-count').dataset.joints = String(joints);
  $('frame-count').textContent = String(frames);
  $('fps').textContent = String(fps);
  $('mean-error').textContent = fmtCm(mean);
  $('mean-error').dataset.errorCm = String(mean);
  $('runtime').textContent = runtime;
}

export function showFrame({ frame, frames, fps, error, joint }) {
  $('frame-number').textContent = `${frame} / ${frames - 1}`;
  const e = $('frame-error');
  e.textContent = fmtCm(error);
  e.dataset.frame = String(frame);
  e.dataset.errorCm = String(error);
  e.style.color = hsl(errorHsl(error, showFrame.top || 1));
  $('frame-joint').textContent = joint;
  $('scrub').value = String(frame);
  $('time').textContent = `frame ${frame}  ·  ${(frame / fps).toFixed(2)} s / ${((frames - 1) / fps).toFixed(2)} s`;
  for (const b of $('worst-list').querySelectorAll('button'))
    b.classList.toggle('current', Number(b.dataset.frame) === frame);
}

const hsl = ({ h, s, l }) => `hsl(${h}, ${s * 100}%, ${l * 100}%)`;
const span = (className, textContent) => Object.assign(document.createElement('span'), { className, textContent });

// The colour ramp of errorHsl from 0 to top cm, drawn with the function the joints use.
export function showLegend(top) {
  showFrame.top = top;
  const canvas = $('legend'), g = canvas.getContext('2d');
  for (let x = 0; x < canvas.width; ++x) {
    g.fillStyle = hsl(errorHsl((x / (canvas.width - 1)) * top, top));
    g.fillRect(x, 0, 1, canvas.height);
  }
  const ticks = [0, top / 2, top].map((v) => `${+v.toPrecision(3)} cm`);
  $('legend-ticks').replaceChildren(...ticks.map((t) => span('', t)));
  $('legend').dataset.topCm = String(top);
}

// worst: [{frame, joint (name), error}]; onPick(frame) when one is clicked.
export function showWorst(worst, onPick) {
  const items = worst.map((w, i) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.dataset.frame = String(w.frame);
    b.dataset.errorCm = String(w.error);
    b.title = `frame ${w.frame}: ${w.error} cm at ${w.joint}`;
    b.append(span('rank', `${i + 1}.`), span('frame', `#${w.frame}`), span('joint', w.joint),
      span('error', fmtCm(w.error)));
    b.addEventListener('click', () => onPick(w.frame));
    const li = document.createElement('li');
    li.append(b);
    return li;
  });
  $('worst-list').replaceChildren(...items);
}

// handlers: { onScrub(frame), onPlayToggle(), onMode('side'|'overlay'), onStep(delta), onFrameCamera() }.
// Keys: space plays or pauses, the arrows step a frame, f frames the camera on this frame's pose.
export function bindControls(frames, handlers) {
  const scrub = $('scrub');
  scrub.max = String(frames - 1);
  scrub.oninput = () => handlers.onScrub(Number(scrub.value));
  $('play').onclick = () => handlers.onPlayToggle();
  $('mode-side').onclick = () => handlers.onMode('side');
  $('mode-overlay').onclick = () => handlers.onMode('overlay');
  document.onkeydown = (e) => {
    if (e.target instanceof HTMLInputElement && e.target.type !== 'range') return;
    if (e.key === ' ') handlers.onPlayToggle();
    else if (e.key === 'ArrowRight') handlers.onStep(1);
    else if (e.key === 'ArrowLeft') handlers.onStep(-1);
    else if (e.key === 'f') handlers.onFrameCamera();
    else return;
    e.preventDefault();
  };
}

export function showPlaying(playing) {
  $('play').innerHTML = playing ? '&#10074;&#10074;' : '&#9654;';
  $('play').dataset.playing = String(playing);
}

export function showMode(mode) {
  $('mode-side').classList.toggle('active', mode === 'side');
  $('mode-overlay').classList.toggle('active', mode === 'overlay');
}

// onFiles([File, ...]) for files picked with the input or dropped anywhere on the page.
export function bindFiles(onFiles) {
  const input = $('file-input'), hint = $('drop-hint');
  input.onchange = () => { if (input.files.length) onFiles([...input.files]); input.value = ''; };
  let depth = 0;
  window.addEventListener('dragenter', (e) => { e.preventDefault(); hint.hidden = ++depth <= 0; });
  window.addEventListener('dragleave', () => { hint.hidden = --depth <= 0; });
  window.addEventListener('dragover', (e) => e.preventDefault());
  window.addEventListener('drop', (e) => {
    e.preventDefault();
    depth = 0;
    hint.hidden = true;
    if (e.dataTransfer.files.length) onFiles([...e.dataTransfer.files]);
  });
}
