#include "engine/jobs/interactive_jobs.h"

#include "engine/jobs/interactive_session.h"
#include "engine/jobs/registry.h"

namespace reorient {

void register_interactive_kinds(JobRegistry* r) {
  r->add<InteractiveConfig>(
      "sim.interactive",
      "Live rollout of a trained policy (teacher, ours, student): set its goal, reset, pause, "
      "step and watch it from the dashboard (POST /api/jobs/{id}/controls)",
      run_interactive);
  r->set_control("sim.interactive",
                 [](const json& body) { return parse_session_control(body).to_json(); });
}

}  // namespace reorient
