// The base of the dashboard's three.js views (cloud_viewer.js, surface_viewer.js): the WebGL
// renderer and its canvas in the container, a scene, a z-up perspective camera, orbit
// controls, resizing with the container, rendering on demand (one frame after a change or a
// camera move, not a loop) and disposal.
//
// Subclasses add their objects to `this.scene` and may override onViewChanged() (a camera
// move), onResize(w, h) and draw() (what one frame renders); they call this.resize() once
// they are built, and super.dispose() from their dispose().

import { Color, LinearSRGBColorSpace, PerspectiveCamera, Scene, WebGLRenderer } from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';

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

/** True when the browser can create a WebGL context. */
export function webglAvailable() {
  try {
    const c = document.createElement('canvas');
    return Boolean(c.getContext('webgl2') || c.getContext('webgl'));
  } catch {
    return false;
  }
}

export class ViewerBase {
  /**
   * @param {HTMLElement} container sized by CSS; the canvas fills it
   * @param {{ariaLabel: string, fov: number, near: number, far: number}} opts
   */
  constructor(container, { ariaLabel, fov, near, far }) {
    this.container = container;
    this.renderer = createViewerRenderer(container, ariaLabel);
    this.canvas = this.renderer.domElement;
    this.scene = new Scene();
    this.camera = new PerspectiveCamera(fov, 1, near, far);
    this.camera.up.set(0, 0, 1); // z-up
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.addEventListener('change', () => this.onViewChanged());
    this.frame = 0;
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(container);
  }

  /** The camera moved (orbit controls). */
  onViewChanged() {
    this.render();
  }

  /** The container is now w x h pixels (the renderer and camera follow already). */
  onResize() {}

  resize() {
    const w = Math.max(1, this.container.clientWidth);
    const hgt = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, hgt, true);
    this.onResize(w, hgt);
    this.camera.aspect = w / hgt;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  /** One frame. */
  draw() {
    this.renderer.render(this.scene, this.camera);
  }

  /** Draws on the next animation frame (once, however often it is asked for before). */
  render() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      this.draw();
    });
  }

  dispose() {
    cancelAnimationFrame(this.frame);
    this.resizeObserver.disconnect();
    this.controls.dispose();
    this.renderer.dispose();
    this.renderer.forceContextLoss();
    this.canvas.remove();
  }
}
