// The diagnostics' views, one module each (loaded on first use; the sweep's brings three.js),
// the fetching of a job's diagnostic documents and images, and the event hub that links two
// views of the same diagnostic (the report's columns follow each other's axis pair and camera).
//
// A view module exports mount(host, data, ctx) → {el, destroy(), follow?(type, value)}.

import { apiPath, get } from '../api.js';
import { readDiagnostic } from '../lib/diagnostics.js';

const MODULES = {
  rotation_sweep: () => import('./diag_sweep.js'),
  axis_delta_cosine: () => import('./diag_axis_cosine.js'),
  rotation_tsne: () => import('./diag_tsne.js'),
  symmetry_stress: () => import('./diag_symmetry.js'),
  calibration: () => import('./diag_calibration.js'),
};

export const viewModule = (diagnostic) => (MODULES[diagnostic] ? MODULES[diagnostic]() : Promise.reject(new Error(`no view for ${diagnostic}`)));

const artifactPath = (jobId, path) => apiPath('getArtifact', { id: jobId, path });

/** A diagnostic artifact (lib/diagnostics.js diagnosticArtifacts entry) of a job, read; throws
 * when it does not hold a diagnostic. */
export async function loadDiagnostic(jobId, artifact, signal) {
  const doc = await get(artifactPath(jobId, artifact.path), { signal });
  const data = readDiagnostic(doc, artifact.diagnostic);
  if (!data) throw new Error(`${artifact.path} holds no ${artifact.diagnostic} data`);
  return { ...artifact, jobId, data, object: data.object || artifact.object };
}

/** ctx.fetchImage for a job: an artifact as an object URL (the token goes as a header). */
export function imageFetcher(jobId) {
  return async (path) => URL.createObjectURL(await get(artifactPath(jobId, path), { as: 'blob' }));
}

/** Views subscribe ({follow(type, value)}); an emitter's own view is skipped. */
export class ViewLink {
  constructor() {
    this.views = new Set();
  }

  on(view) {
    this.views.add(view);
  }

  off(view) {
    this.views.delete(view);
  }

  emit(type, value, source) {
    for (const v of this.views) if (v !== source && v.follow) v.follow(type, value);
  }
}
