// The interactive job kind: sim.interactive, a live rollout of a trained policy that takes
// controls (engine/jobs/interactive_session.h, docs/interactive_contract.md).
#pragma once

namespace reorient {

class JobRegistry;
void register_interactive_kinds(JobRegistry* r);

}  // namespace reorient
