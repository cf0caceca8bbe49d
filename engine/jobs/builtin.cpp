#include "engine/jobs/builtin.h"

#include "engine/assets/sample_job.h"
#include "engine/jobs/diagnostics_jobs.h"
#include "engine/jobs/encoder_jobs.h"
#include "engine/jobs/interactive_jobs.h"
#include "engine/jobs/policy_jobs.h"
#include "engine/jobs/registry.h"
#include "engine/jobs/render_jobs.h"
#include "engine/jobs/sim_jobs.h"

namespace reorient {

void register_builtin_kinds(JobRegistry* r) {
  r->add<AssetsSampleConfig>(
      "assets.sample",
      "Sample an object's coloured surface cloud at an orientation; write PLY + PNG preview",
      run_assets_sample);
  register_encoder_kinds(r);
  register_render_kinds(r);
  register_diagnostics_kinds(r);
  register_policy_kinds(r);
  register_sim_kinds(r);
  register_interactive_kinds(r);
}

}  // namespace reorient
