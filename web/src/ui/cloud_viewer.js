// three.js viewer of a decoded point cloud (lib/cloud.js): orbit controls, point size in
// pixels, true colours or one colour per cloud (group). Renders on demand (after a change or a
// camera move), not in a loop.

import {
  BufferAttribute,
  BufferGeometry,
  Color,
  LinearSRGBColorSpace,
  PerspectiveCamera,
  Points,
  PointsMaterial,
  Scene,
  Vector3,
  WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { cloudBounds, groupColors } from '../lib/cloud.js';

export const VIEWER_BACKGROUND = [0xf3, 0xf4, 0xf6];

/**
 * The WebGL renderer of the 3D views (point clouds, sweep surfaces), its canvas appended to
 * `container`. Colours are display (sRGB) values drawn as they are, with no colour-management
 * conversion (which would wash them out); the background likewise.
 */
export function createViewerRenderer(container, ariaLabel) {
  const renderer = new WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
  renderer.outputColorSpace = LinearSRGBColorSpace;
  const [r, g, b] = VIEWER_BACKGROUND.map((c) => c / 255);
  renderer.setClearColor(new Color().setRGB(r, g, b, LinearSRGBColorSpace), 1);
  renderer.domElement.setAttribute('role', 'img');
  renderer.domElement.setAttribute('aria-label', ariaLabel);
  container.append(renderer.domElement);
  return renderer;
}

export class CloudViewer {
  /** @param {HTMLElement} container sized by CSS; the canvas fills it */
  constructor(container) {
    this.container = container;
    this.renderer = createViewerRenderer(container, 'point cloud view (drag to rotate, scroll to zoom)');
    this.canvas = this.renderer.domElement;

    this.scene = new Scene();
    this.camera = new PerspectiveCamera(45, 1, 0.001, 1000);
    this.camera.up.set(0, 0, 1); // clouds are z-up
    this.camera.position.set(1, -1.4, 0.9);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.addEventListener('change', () => this.render());

    this.material = new PointsMaterial({ size: 3, sizeAttenuation: false, vertexColors: true });
    this.geometry = null;
    this.points = null;
    this.cloud = null;
    this.colorMode = 'true';
    this.fitted = false;
    this.frame = 0;

    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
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
    if (!this.fitted) this.resetView();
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

  /** Frame the whole cloud. */
  resetView() {
    if (!this.cloud) return;
    const b = cloudBounds(this.cloud.positions);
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

  resize() {
    const w = Math.max(1, this.container.clientWidth);
    const hgt = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, hgt, true);
    this.camera.aspect = w / hgt;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      this.renderer.render(this.scene, this.camera);
    });
  }

  dispose() {
    cancelAnimationFrame(this.frame);
    this.resizeObserver.disconnect();
    this.controls.dispose();
    if (this.geometry) this.geometry.dispose();
    this.material.dispose();
    this.renderer.dispose();
    this.renderer.forceContextLoss();
    this.canvas.remove();
  }
}

/** True when the browser can create a WebGL context. */
export function webglAvailable() {
  try {
    const c = document.createElement('canvas');
    return Boolean(c.getContext('webgl2') || c.getContext('webgl'));
  } catch {
    return false;
  }
}
