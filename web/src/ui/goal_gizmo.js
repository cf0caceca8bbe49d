// The live session's goal gizmo: a small z-up three.js view (viewer_base.js: the sim's world
// frame is z-up, so z, the palm normal, points up) of a cube with coloured faces, its axes and
// the world's xy grid, turned with three.js' TransformControls in rotate mode. The rings are
// the world's x, y and z axes; the goal is taken when a drag ends (onDragEnd), so one drag is
// one control. Quaternions cross this module's boundary in the API's order [w, x, y, z]
// (lib/quaternion.js converts; three.js orders them x, y, z, w). Loaded on first use, like the
// cloud viewer.
//
// ringPoint(axis) is for tests and people alike: where on the screen (client pixels) a point
// of that ring lies that a pointer can grab: checked the way TransformControls picks a handle.

import { AxesHelper, BoxGeometry, Color, GridHelper, LinearSRGBColorSpace, Mesh, MeshBasicMaterial, Raycaster, Vector2, Vector3 } from 'three';
import { TransformControls } from 'three/examples/jsm/controls/TransformControls.js';
import { angleBetween, fromThree, normalize, toThree } from '../lib/quaternion.js';
import { ViewerBase } from './viewer_base.js';

export { webglAvailable } from './viewer_base.js';

/** The faces' colours, +x -x +y -y +z -z (BoxGeometry's material order). */
const FACE_COLOURS = [0xc83232, 0xf08c1e, 0x23a046, 0x2864d2, 0xf0d228, 0xf5f5f5];
const CAMERA_DIR = new Vector3(1, -1.4, 0.85).normalize();
/** A narrow field of view: TransformControls turns by a fixed angle per pixel that grows with
 * tan(fov / 2); at 15 degrees about 1 degree per pixel of a 300-pixel view. */
const FOV = 15;
const DISTANCE = 9;

const linear = (hex) => new Color().setHex(hex, LinearSRGBColorSpace);

export class GoalGizmo extends ViewerBase {
  /**
   * @param {HTMLElement} container sized by CSS
   * @param {{onDragEnd?: (e: {quaternion: number[], start: number[]}) => void,
   *          onChange?: (quaternion: number[]) => void}} [hooks] onDragEnd: a drag ended with the
   *   goal at `quaternion` (from `start`); onChange: the goal shown moved (during a drag too)
   */
  constructor(container, hooks = {}) {
    super(container, { ariaLabel: 'goal orientation gizmo (drag a ring to turn the goal, elsewhere to orbit)', fov: FOV, near: 0.1, far: 200 });
    this.hooks = hooks;
    this.camera.position.copy(CAMERA_DIR).multiplyScalar(DISTANCE);
    this.controls.target.set(0, 0, 0);
    this.controls.update();

    this.materials = FACE_COLOURS.map((c) => new MeshBasicMaterial({ color: linear(c) }));
    this.geometry = new BoxGeometry(0.9, 0.9, 0.9);
    this.cube = new Mesh(this.geometry, this.materials);
    this.cube.add(new AxesHelper(0.8)); // the goal's own axes: x red, y green, z blue
    this.scene.add(this.cube);
    const grid = new GridHelper(2.4, 6, linear(0x9aa1ab), linear(0xc9ced6));
    grid.rotation.x = Math.PI / 2; // the world's xy plane (three's grid lies in xz)
    grid.position.z = -0.75;
    this.scene.add(grid);
    this.grid = grid;

    this.transform = new TransformControls(this.camera, this.canvas);
    this.transform.setMode('rotate');
    this.transform.setSpace('world'); // the rings are the world's axes
    this.transform.setSize(2.6);
    this.transform.showE = false; // no view-axis ring: every ring is a world axis
    this.transform.attach(this.cube);
    this.scene.add(this.transform.getHelper());
    this.dragStart = null;
    this.transform.addEventListener('change', () => this.render());
    this.transform.addEventListener('objectChange', () => {
      if (this.hooks.onChange) this.hooks.onChange(this.quaternion());
    });
    this.transform.addEventListener('dragging-changed', (e) => {
      this.controls.enabled = !e.value; // no orbiting while a ring turns
      if (e.value) {
        this.dragStart = this.quaternion();
      } else {
        const start = this.dragStart ?? this.quaternion();
        this.dragStart = null;
        if (this.hooks.onDragEnd) this.hooks.onDragEnd({ quaternion: this.quaternion(), start });
      }
    });
    this.resize();
  }

  /** The goal shown, [w, x, y, z] (unit, w >= 0). */
  quaternion() {
    return normalize(fromThree(this.cube.quaternion)) ?? [1, 0, 0, 0];
  }

  /** Shows the goal `q` ([w, x, y, z]); ignored during a drag (the user's hand wins). */
  setQuaternion(q) {
    const u = normalize(q);
    if (!u || this.dragStart) return;
    this.cube.quaternion.fromArray(toThree(u));
    this.render();
    if (this.hooks.onChange) this.hooks.onChange(this.quaternion());
  }

  /** Whether the rings can be dragged (orbiting always works). */
  setEnabled(on) {
    this.transform.enabled = Boolean(on);
    this.transform.getHelper().visible = Boolean(on);
    this.render();
  }

  get dragging() {
    return this.dragStart !== null;
  }

  /** The angle (rad) the goal turned since the drag began; null when not dragging. */
  dragAngle() {
    return this.dragStart ? angleBetween(this.dragStart, this.quaternion()) : null;
  }

  /**
   * A point of ring `axis` ('X', 'Y' or 'Z') that the pointer can grab, in client pixels
   * ({x, y}), or null when none is (the ring hidden, edge-on, the view not laid out): of the
   * points on the ring's centre line that a ray through them picks as that ring, the one
   * nearest the camera (away from the other rings).
   */
  ringPoint(axis = 'Z') {
    const helper = this.transform.getHelper();
    this.camera.updateMatrixWorld();
    helper.updateMatrixWorld(true);
    const gizmo = helper.children.find((c) => c.isTransformControlsGizmo);
    const picker = gizmo?.picker?.rotate;
    const handle = picker?.children.find((c) => c.name === axis);
    const rect = this.canvas.getBoundingClientRect();
    if (!handle || !handle.visible || rect.width < 2 || rect.height < 2) return null;
    const raycaster = new Raycaster();
    const ndc = new Vector2();
    let best = null;
    for (let i = 0; i < 72; i++) {
      const t = (i / 72) * 2 * Math.PI;
      const [c, s] = [0.5 * Math.cos(t), 0.5 * Math.sin(t)];
      const local = axis === 'X' ? new Vector3(0, c, s) : axis === 'Y' ? new Vector3(c, 0, s) : new Vector3(c, s, 0);
      const world = local.applyMatrix4(handle.matrixWorld);
      const p = world.clone().project(this.camera);
      if (Math.abs(p.x) > 0.95 || Math.abs(p.y) > 0.95) continue;
      ndc.set(p.x, p.y);
      raycaster.setFromCamera(ndc, this.camera);
      const hit = raycaster.intersectObject(picker, true).find((x) => x.object.visible);
      if (!hit || hit.object !== handle) continue;
      const depth = world.distanceTo(this.camera.position);
      if (!best || depth < best.depth) best = { depth, x: rect.left + ((p.x + 1) / 2) * rect.width, y: rect.top + ((1 - p.y) / 2) * rect.height };
    }
    return best ? { x: best.x, y: best.y } : null;
  }

  /** Back to the default camera (the goal is kept). */
  resetView() {
    this.camera.position.copy(CAMERA_DIR).multiplyScalar(DISTANCE);
    this.camera.zoom = 1;
    this.camera.updateProjectionMatrix();
    this.controls.target.set(0, 0, 0);
    this.controls.update();
    this.render();
  }

  dispose() {
    this.transform.detach();
    this.transform.dispose();
    this.geometry.dispose();
    for (const m of this.materials) m.dispose();
    this.grid.geometry.dispose();
    this.grid.material.dispose();
    super.dispose();
  }
}
