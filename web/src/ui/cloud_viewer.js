// three.js viewer of a decoded point cloud (lib/cloud.js): orbit controls, point size in
// pixels, true colours or one colour per cloud (group). Renders on demand (after a change or a
// camera move), not in a loop (viewer_base.js).

import { BufferAttribute, BufferGeometry, Points, PointsMaterial, Vector3 } from 'three';
import { cloudBounds, groupColors } from '../lib/cloud.js';
import { ViewerBase } from './viewer_base.js';

export { webglAvailable } from './viewer_base.js';

export class CloudViewer extends ViewerBase {
  /**
   * @param {HTMLElement} container sized by CSS; the canvas fills it
   * @param {{autoFit?: boolean}} [opts] autoFit (default): frame the first cloud shown; false:
   *   the owner frames it (fitBounds, copyViewFrom), as the side-by-side pair does
   */
  constructor(container, { autoFit = true } = {}) {
    super(container, { ariaLabel: 'point cloud view (drag to rotate, scroll to zoom)', fov: 45, near: 0.001, far: 1000 });
    this.camera.position.set(1, -1.4, 0.9);

    this.material = new PointsMaterial({ size: 3, sizeAttenuation: false, vertexColors: true });
    this.geometry = null;
    this.points = null;
    this.cloud = null;
    this.colorMode = 'true';
    this.fitted = false;
    this.autoFit = autoFit;
    /** called after every camera move (orbit controls, a new framing): (viewer) => void */
    this.onCamera = null;
    this.resize();
  }

  /** @param {{count:number, groups:number[], positions:Float32Array, colors:Uint8Array}} cloud */
  setCloud(cloud) {
    this.cloud = cloud;
    const geometry = new BufferGeometry();
    geometry.setAttribute('position', new BufferAttribute(cloud.positions, 3));
    geometry.setAttribute('color', new BufferAttribute(this.colorsFor(cloud), 3, true));
    geometry.computeBoundingSphere();
    if (this.points) this.scene.remove(this.points);
    if (this.geometry) this.geometry.dispose();
    this.geometry = geometry;
    this.points = new Points(geometry, this.material);
    this.scene.add(this.points);
    if (!this.fitted && this.autoFit) this.resetView();
    this.render();
  }

  colorsFor(cloud) {
    return this.colorMode === 'groups' ? groupColors(cloud.groups, cloud.count) : cloud.colors;
  }

  /** 'true' (the cloud's rgb) or 'groups' (one palette colour per cloud). */
  setColorMode(mode) {
    this.colorMode = mode;
    if (this.cloud && this.geometry) {
      this.geometry.setAttribute('color', new BufferAttribute(this.colorsFor(this.cloud), 3, true));
      this.render();
    }
  }

  setPointSize(px) {
    this.material.size = px;
    this.render();
  }

  /** The bounds of the cloud shown (cloudBounds), null before one is. */
  bounds() {
    return this.cloud ? cloudBounds(this.cloud.positions) : null;
  }

  /** Frame the whole cloud. */
  resetView() {
    if (this.cloud) this.fitBounds(this.bounds());
  }

  /** Frame the box `b` ({center, radius}) from the default direction. */
  fitBounds(b) {
    const r = b.radius > 0 ? b.radius : 1;
    const center = new Vector3(...b.center);
    const dir = new Vector3(1, -1.4, 0.9).normalize();
    const dist = r / Math.sin((this.camera.fov * Math.PI) / 360) * 1.1;
    this.camera.position.copy(center).addScaledVector(dir, dist);
    this.camera.near = Math.max(dist / 1000, 1e-5);
    this.camera.far = dist * 100;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(center);
    this.controls.update();
    this.fitted = true;
    this.render();
  }

  /** Take another viewer's camera (position, target, clipping): the same view of the scene. */
  copyViewFrom(other) {
    this.camera.position.copy(other.camera.position);
    this.camera.near = other.camera.near;
    this.camera.far = other.camera.far;
    this.camera.zoom = other.camera.zoom;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(other.controls.target);
    this.controls.update();
    this.fitted = other.fitted;
    this.render();
  }

  onViewChanged() {
    super.onViewChanged();
    if (this.onCamera) this.onCamera(this);
  }

  /** The camera as text (position, target; 6 digits), kept on the container as data-camera
   * after each frame so that people and tests can compare two views. */
  cameraKey() {
    return [...this.camera.position.toArray(), ...this.controls.target.toArray()].map((v) => v.toPrecision(6)).join(',');
  }

  draw() {
    super.draw();
    this.container.dataset.camera = this.cameraKey();
  }

  dispose() {
    if (this.geometry) this.geometry.dispose();
    this.material.dispose();
    super.dispose();
  }
}
