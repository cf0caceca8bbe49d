// three.js viewer of one rotation-sweep surface: the grid of mean embedding distances over two
// rotation angles as a height field coloured by the diagnostics' colour map (blue low, red
// high), with its grid lines, a floor grid, degree ticks on both angle axes, distance ticks on a
// vertical axis (HTML labels through CSS2DRenderer), orbit controls and a hover read-out.
// Heights and colours use the range given (`setRange`), so two viewers with one range are
// comparable. Renders on demand, not in a loop (viewer_base.js).

import {
  BufferAttribute,
  BufferGeometry,
  DoubleSide,
  Float32BufferAttribute,
  LineBasicMaterial,
  LineSegments,
  Mesh,
  MeshBasicMaterial,
  Raycaster,
  SphereGeometry,
  Vector2,
  Vector3,
} from 'three';
import { CSS2DObject, CSS2DRenderer } from 'three/examples/jsm/renderers/CSS2DRenderer.js';
import { colorAt, degreeTicks, niceTicks } from '../lib/diagnostics.js';
import { formatNumber } from '../lib/format.js';
import { ViewerBase } from './viewer_base.js';

/** Height of the highest value (the angle axes span -1..1). */
const HEIGHT = 1.1;
const HOME = { position: [2.5, -3.0, 2.3], target: [0, 0, HEIGHT * 0.42] };

export class SurfaceViewer extends ViewerBase {
  /** @param {HTMLElement} container sized by CSS, position: relative; canvas and labels fill it */
  constructor(container) {
    super(container, { ariaLabel: 'rotation sweep surface (drag to rotate, scroll to zoom)', fov: 40, near: 0.01, far: 100 });
    this.labels = new CSS2DRenderer();
    this.labels.domElement.className = 'surface-labels';
    container.append(this.labels.domElement);

    this.viewListeners = new Set();
    this.applyingView = false;

    this.surfaceMaterial = new MeshBasicMaterial({ vertexColors: true, side: DoubleSide, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 });
    this.gridMaterial = new LineBasicMaterial({ color: 0x20242a, transparent: true, opacity: 0.28 });
    this.frameMaterial = new LineBasicMaterial({ color: 0x9aa1ab });
    this.marker = new Mesh(new SphereGeometry(0.03, 12, 8), new MeshBasicMaterial({ color: 0x111111 }));
    this.marker.visible = false;
    this.scene.add(this.marker);
    this.objects = []; // what setSurface adds (disposed on the next)
    this.surface = null;
    this.range = { lo: 0, hi: 1 };
    this.hoverListeners = new Set();
    this.raycaster = new Raycaster();

    this.onPointerMove = (e) => this.hover(e);
    this.onPointerLeave = () => this.hover(null);
    this.canvas.addEventListener('pointermove', this.onPointerMove);
    this.canvas.addEventListener('pointerleave', this.onPointerLeave);
    this.setView(HOME);
    this.resize();
  }

  /**
   * @param {{angles: number[], mean: number[][], std: number[][], xAxis: string, yAxis: string}} s
   *   mean[row = y angle index][col = x angle index]
   */
  setSurface(s) {
    this.surface = s;
    this.build();
  }

  setRange(lo, hi) {
    this.range = { lo, hi: hi > lo ? hi : lo + 1 };
    if (this.surface) this.build();
  }

  /** Listeners of the hovered grid point: {i, j, x, y, mean, std} or null. */
  onHover(f) {
    this.hoverListeners.add(f);
  }

  /** Listeners of camera moves (to link two viewers). */
  onViewChange(f) {
    this.viewListeners.add(f);
  }

  getView() {
    return { position: this.camera.position.toArray(), target: this.controls.target.toArray() };
  }

  setView(v) {
    this.applyingView = true;
    this.camera.position.fromArray(v.position);
    this.controls.target.fromArray(v.target);
    this.controls.update();
    this.applyingView = false;
    this.render();
  }

  resetView() {
    this.setView(HOME);
    for (const f of this.viewListeners) f(this.getView());
  }

  // ---- geometry ------------------------------------------------------------------------------

  clear() {
    for (const o of this.objects) {
      this.scene.remove(o);
      o.geometry?.dispose();
    }
    this.objects = [];
    this.mesh = null;
  }

  add(o) {
    this.scene.add(o);
    this.objects.push(o);
    return o;
  }

  label(text, pos, className) {
    const el = document.createElement('div');
    el.className = `surface-label ${className}`;
    el.textContent = text;
    const o = new CSS2DObject(el);
    o.position.set(...pos);
    return this.add(o);
  }

  build() {
    this.clear();
    const s = this.surface;
    const ny = s.mean.length;
    const nx = ny ? s.mean[0].length : 0;
    if (nx < 2 || ny < 2) return this.render();
    const ax = s.angles.slice(0, nx);
    const ay = s.angles.slice(0, ny);
    const [x0, x1] = [ax[0], ax[nx - 1]];
    const [y0, y1] = [ay[0], ay[ny - 1]];
    const px = (deg) => -1 + (2 * (deg - x0)) / (x1 - x0 || 1);
    const py = (deg) => -1 + (2 * (deg - y0)) / (y1 - y0 || 1);
    const { lo, hi } = this.range;
    const t = (v) => (v - lo) / (hi - lo);
    const pz = (v) => Math.min(1.15, Math.max(-0.05, t(v))) * HEIGHT;
    this.px = px;
    this.py = py;
    this.pz = pz;
    this.grid = { nx, ny, ax, ay };

    // the surface: one vertex per grid point, two triangles per cell whose corners are defined
    const pos = new Float32Array(nx * ny * 3);
    const col = new Uint8Array(nx * ny * 3);
    const ok = new Uint8Array(nx * ny);
    for (let j = 0; j < ny; j++) {
      for (let i = 0; i < nx; i++) {
        const k = j * nx + i;
        const v = s.mean[j][i];
        ok[k] = Number.isFinite(v) ? 1 : 0;
        pos.set([px(ax[i]), py(ay[j]), ok[k] ? pz(v) : 0], 3 * k);
        col.set(colorAt(t(v)), 3 * k);
      }
    }
    const index = [];
    const lines = [];
    for (let j = 0; j < ny; j++) {
      for (let i = 0; i < nx; i++) {
        const k = j * nx + i;
        if (i + 1 < nx && ok[k] && ok[k + 1]) lines.push(k, k + 1);
        if (j + 1 < ny && ok[k] && ok[k + nx]) lines.push(k, k + nx);
        if (i + 1 < nx && j + 1 < ny && ok[k] && ok[k + 1] && ok[k + nx] && ok[k + nx + 1]) {
          index.push(k, k + 1, k + nx + 1, k, k + nx + 1, k + nx);
        }
      }
    }
    const geom = new BufferGeometry();
    geom.setAttribute('position', new BufferAttribute(pos, 3));
    geom.setAttribute('color', new BufferAttribute(col, 3, true));
    geom.setIndex(index);
    geom.computeBoundingSphere();
    this.mesh = this.add(new Mesh(geom, this.surfaceMaterial));
    const wire = new BufferGeometry();
    wire.setAttribute('position', new BufferAttribute(pos, 3));
    wire.setIndex(lines);
    this.add(new LineSegments(wire, this.gridMaterial));

    // the frame: floor grid at the degree ticks, the two back walls' lines at the distance
    // ticks, the distance axis on the left corner (its labels never sit over the surface)
    const xt = degreeTicks(x0, x1);
    const yt = degreeTicks(y0, y1);
    const zt = niceTicks(lo, hi, 4);
    const seg = [];
    const line = (a, b) => seg.push(...a, ...b);
    for (const d of xt) line([px(d), -1, 0], [px(d), 1, 0]);
    for (const d of yt) line([-1, py(d), 0], [1, py(d), 0]);
    line([-1, -1, 0], [1, -1, 0]);
    line([1, -1, 0], [1, 1, 0]);
    line([-1, -1, 0], [-1, -1, HEIGHT]);
    line([-1, 1, 0], [-1, 1, HEIGHT]);
    for (const v of zt) {
      const z = pz(v);
      line([-1, 1, z], [1, 1, z]);
      line([-1, -1, z], [-1, 1, z]);
    }
    const frame = new BufferGeometry();
    frame.setAttribute('position', new Float32BufferAttribute(seg, 3));
    this.add(new LineSegments(frame, this.frameMaterial));

    for (const d of xt) this.label(`${formatNumber(d)}°`, [px(d), -1.13, 0], 'tick');
    for (const d of yt) this.label(`${formatNumber(d)}°`, [1.13, py(d), 0], 'tick');
    for (const v of zt) this.label(formatNumber(v), [-1.16, -1, pz(v)], 'tick z');
    this.label(`${s.xAxis} rotation (deg)`, [0.1, -1.62, 0], 'title');
    this.label(`${s.yAxis} rotation (deg)`, [1.62, -0.1, 0], 'title');
    this.label('distance', [-1, -1, HEIGHT + 0.14], 'title');
    this.marker.visible = false;
    this.render();
  }

  // ---- hover ---------------------------------------------------------------------------------

  hover(e) {
    let hit = null;
    if (e && this.mesh && this.grid) {
      const r = this.canvas.getBoundingClientRect();
      const ndc = new Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
      this.raycaster.setFromCamera(ndc, this.camera);
      const [first] = this.raycaster.intersectObject(this.mesh, false);
      if (first) {
        const { nx, ny, ax, ay } = this.grid;
        const i = Math.round(((first.point.x + 1) / 2) * (nx - 1));
        const j = Math.round(((first.point.y + 1) / 2) * (ny - 1));
        if (i >= 0 && j >= 0 && i < nx && j < ny) {
          const mean = this.surface.mean[j][i];
          const std = this.surface.std?.[j]?.[i];
          hit = { i, j, x: ax[i], y: ay[j], mean, std: Number.isFinite(std) ? std : Number.NaN };
          this.marker.position.copy(new Vector3(this.px(ax[i]), this.py(ay[j]), this.pz(mean)));
        }
      }
    }
    const was = this.marker.visible;
    this.marker.visible = Boolean(hit);
    if (hit || was) this.render();
    for (const f of this.hoverListeners) f(hit);
  }

  // ---- drawing -------------------------------------------------------------------------------

  onViewChanged() {
    this.render();
    if (!this.applyingView) for (const f of this.viewListeners) f(this.getView());
  }

  onResize(w, hgt) {
    this.labels.setSize(w, hgt);
  }

  draw() {
    this.renderer.render(this.scene, this.camera);
    this.labels.render(this.scene, this.camera);
  }

  dispose() {
    this.canvas.removeEventListener('pointermove', this.onPointerMove);
    this.canvas.removeEventListener('pointerleave', this.onPointerLeave);
    this.clear();
    this.marker.geometry.dispose();
    this.marker.material.dispose();
    this.surfaceMaterial.dispose();
    this.gridMaterial.dispose();
    this.frameMaterial.dispose();
    super.dispose();
    this.labels.domElement.remove();
  }
}
