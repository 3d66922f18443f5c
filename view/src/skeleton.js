// One character drawn from the runtime's decoded pose: a sphere per joint, a cylinder per bone, and
// a marker on the ground for joint 0 (the simulation bone: the character's root, at the origin of
// character space, facing +z). Positions come from model.decodePose (global, metres, y up); the
// caller moves the whole group to place the character beside the other one.
import * as THREE from 'three';

const UP = new THREE.Vector3(0, 1, 0);

export class SkeletonView {
  constructor(joints, { radius = 0.028, boneRadius = 0.012 } = {}) {
    this.joints = joints;
    this.group = new THREE.Group();
    const material = () => new THREE.MeshLambertMaterial();
    const sphere = new THREE.SphereGeometry(radius, 16, 12);
    const cylinder = new THREE.CylinderGeometry(boneRadius, boneRadius, 1, 10);
    cylinder.translate(0, 0.5, 0);  // from the parent (y = 0) to the child (y = 1)
    this.spheres = [];
    this.bones = [];
    for (let j = 1; j < joints.length; ++j) {
      const s = new THREE.Mesh(sphere, material());
      this.group.add(s);
      this.spheres[j] = s;
      // The hips hang from the simulation bone, which is no bone of the body: no cylinder.
      if (joints[j].parent >= 1) {
        const b = new THREE.Mesh(cylinder, material());
        this.group.add(b);
        this.bones[j] = b;
      }
    }
    this.group.add(rootMarker());
  }

  // 1: opaque; below: see-through (the original under the reconstruction, in the overlay).
  setOpacity(opacity) {
    this.group.traverse((o) => {
      if (!o.material) return;
      o.material.transparent = opacity < 1;
      o.material.opacity = opacity;
      o.material.depthWrite = opacity === 1;
      o.material.needsUpdate = true;
    });
  }

  // positions: Float32Array(jointCount * 3), character space.
  update(positions) {
    const p = new THREE.Vector3(), q = new THREE.Vector3(), d = new THREE.Vector3();
    for (let j = 1; j < this.joints.length; ++j) {
      p.fromArray(positions, 3 * j);
      this.spheres[j].position.copy(p);
      const bone = this.bones[j];
      if (!bone) continue;
      q.fromArray(positions, 3 * this.joints[j].parent);
      d.subVectors(p, q);
      const length = d.length();
      bone.position.copy(q);
      bone.scale.set(1, Math.max(length, 1e-6), 1);
      if (length > 1e-9) bone.quaternion.setFromUnitVectors(UP, d.divideScalar(length));
    }
  }

  // colourOf(j) -> {h, s, l} (h in degrees) for joint j >= 1; a bone takes its child's colour.
  setColours(colourOf) {
    for (let j = 1; j < this.joints.length; ++j) {
      const { h, s, l } = colourOf(j);
      this.spheres[j].material.color.setHSL(h / 360, s, l, THREE.SRGBColorSpace);
      if (this.bones[j]) this.bones[j].material.color.setHSL(h / 360, s, l * 0.85, THREE.SRGBColorSpace);
    }
  }
}

// A flat ring with a tick toward +z: where joint 0 stands and which way it faces.
function rootMarker() {
  const material = new THREE.MeshBasicMaterial({ color: 0x8a94a3, side: THREE.DoubleSide });
  const g = new THREE.Group();
  const ring = new THREE.Mesh(new THREE.RingGeometry(0.16, 0.185, 40), material);
  ring.rotation.x = -Math.PI / 2;
  const tick = new THREE.Mesh(new THREE.PlaneGeometry(0.025, 0.14), material);
  tick.rotation.x = -Math.PI / 2;
  tick.position.set(0, 0, 0.25);
  ring.position.y = tick.position.y = 0.002;  // above the grid
  g.add(ring, tick);
  return g;
}
