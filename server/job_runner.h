// `reorient run --job ID --data DIR`: the process the scheduler starts for one job. It loads the
// job's resolved spec from the store, runs the kind's engine with a StoreRunContext and records
// the final state itself (so the result is kept even when the server is gone meanwhile).
#pragma once

#include <cstdint>
#include <filesystem>

namespace reorient {

/// Exit status: 0 succeeded, 1 failed or cancelled, 2 the job cannot be run (unknown id, not in
/// the running state, invalid stored spec).
int run_job_process(std::int64_t job_id, const std::filesystem::path& data_dir);

}  // namespace reorient
