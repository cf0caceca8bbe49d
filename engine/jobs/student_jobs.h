// policy.train with method "student": the distilled point-cloud student (engine/learn/
// distillation.h) on the cameras' clouds (VisionVecEnv, the "proprio" actor layout), labelled
// by a trained teacher policy reading the privileged state. The job checks the teacher before
// any env is stepped, runs DAgger, validates the student under the protocol every eval.every
// iterations (keeping policy_best.pt) and reports.
//
// The teacher reads the 154-dim "teacher" layout; the student's env gives the 190-dim
// privileged "critic" layout, which holds every teacher part, so the teacher's observation is a
// fixed column selection of it (teacher_columns), the same numbers the teacher's own env writes.
#pragma once

#include <torch/torch.h>

#include <string>

#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/jobs/policy_jobs.h"

namespace reorient {

/// Indices (154) into the critic layout of the teacher layout's values, in its order.
torch::Tensor teacher_columns();

/// The teacher policy of a student run, checked against the student's env (`spec`, built but not
/// stepped) before anything runs: the file is a policy checkpoint of method teacher whose
/// observation (the "teacher" layout, 154, taken from the env's privileged "critic" layout) and
/// action count match; RunError naming `field` and both layouts otherwise.
learn::ActorCritic load_teacher_for(const std::string& path, const learn::VecEnvSpec& spec,
                                    const std::string& field);

void run_student_train(const PolicyTrainJobConfig& cfg, RunContext& ctx);

}  // namespace reorient
