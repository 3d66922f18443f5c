// The 3D view: renderer, lights, ground grid, an orbit camera that frames the two characters, and
// HTML labels over their heads. It draws on demand (a pose or the camera changed), not every
// animation frame, so an idle page costs nothing.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

export class Stage {
  constructor(container, labels) {
    this.container = container;
    this.labelsEl = labels;
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    container.prepend(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1b1f26);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x445566, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(2, 5, 4);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(10, 20, 0x4a5361, 0x2f3540);
    this.scene.add(grid);

    this.camera = new THREE.PerspectiveCamera(35, 1, 0.05, 100);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.requestRender());
    this.labels = [];
    this.dirty = true;
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    const loop = () => {
      if (this.dirty) this.render();
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  add(object) { this.scene.add(object); this.requestRender(); }
  remove(object) { this.scene.remove(object); this.requestRender(); }
  requestRender() { this.dirty = true; }

  resize() {
    const w = Math.max(1, this.container.clientWidth), h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  // Points the camera at box (a THREE.Box3 around both characters over the clip), from the front
  // (+z: the way the characters face) and a little above and to the side, near enough that the
  // box fills the view.
  frame(box) {
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    const fov = THREE.MathUtils.degToRad(this.camera.fov);
    const fitHeight = size.y / 2 / Math.tan(fov / 2);
    const fitWidth = size.x / 2 / Math.tan(fov / 2) / this.camera.aspect;
    const distance = 1.15 * Math.max(fitHeight, fitWidth) + size.z / 2;
    const direction = new THREE.Vector3(0.25, 0.22, 1).normalize();
    this.camera.position.copy(centre).addScaledVector(direction, distance);
    this.controls.target.copy(centre);
    this.controls.update();
    this.requestRender();
  }

  // labels: [{ text, position: THREE.Vector3 (world) }], kept over those points as the camera moves.
  setLabels(labels) {
    this.labelsEl.replaceChildren();
    this.labels = labels.map((l) => {
      const el = document.createElement('div');
      el.textContent = l.text;
      this.labelsEl.append(el);
      return { el, position: l.position };
    });
    this.requestRender();
  }

  render() {
    this.dirty = false;
    this.renderer.render(this.scene, this.camera);
    const w = this.container.clientWidth, h = this.container.clientHeight, v = new THREE.Vector3();
    for (const l of this.labels) {
      v.copy(l.position).project(this.camera);
      l.el.style.left = `${((v.x + 1) / 2) * w}px`;
      l.el.style.top = `${((1 - v.y) / 2) * h}px`;
      l.el.hidden = v.z > 1;
    }
  }
}
