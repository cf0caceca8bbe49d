// Registration of every built-in job kind. Each engine module exposes one
// `register_<module>_kinds(JobRegistry*)`; this is the one place that calls them all.
#pragma once

namespace reorient {
class JobRegistry;
void register_builtin_kinds(JobRegistry* registry);
}  // namespace reorient
