#include "engine/jobs/builtin.h"

#include "engine/jobs/registry.h"

namespace reorient {

void register_builtin_kinds(JobRegistry* registry) { (void)registry; }

}  // namespace reorient
