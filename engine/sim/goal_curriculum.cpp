#include "engine/sim/goal_curriculum.h"

#include <utility>

#include "engine/core/error.h"

namespace reorient {

GoalDistribution GoalDistribution::of(const TaskConfig& task) {
  return {task.goal_sampling, task.goal_axis, task.goal_angle, task.object_reset_rotation};
}

void GoalDistribution::apply_to(TaskConfig* task) const {
  task->goal_sampling = sampling;
  task->goal_axis = axis;
  task->goal_angle = angle;
  task->object_reset_rotation = reset;
}

json GoalDistribution::to_json() const {
  return {{"goal_sampling", enum_name(sampling)},
          {"goal_axis", enum_name(axis)},
          {"goal_angle", {angle[0], angle[1]}},
          {"object_reset_rotation", enum_name(reset)}};
}

void GoalStage::validate(const std::string& path) const {
  if (goal_angle[0] > goal_angle[1])
    throw ConfigError(path + ".goal_angle", "range must have lo <= hi");
}

GoalCurriculum::GoalCurriculum(GoalCurriculumConfig config, const TaskConfig& task)
    : config_(std::move(config)), final_(GoalDistribution::of(task)) {}

GoalDistribution GoalCurriculum::goals_of(int stage) const {
  if (stage < 0 || stage > final_stage())
    throw std::out_of_range("GoalCurriculum: stage " + std::to_string(stage) + " of 0.." +
                            std::to_string(final_stage()));
  if (stage == final_stage()) return final_;
  const GoalStage& s = config_.stages[static_cast<std::size_t>(stage)];
  return {s.goal_sampling, s.goal_axis, s.goal_angle, s.object_reset_rotation};
}

double GoalCurriculum::advance_at() const {
  return at_final() ? 0.0 : config_.stages[static_cast<std::size_t>(stage_)].advance_at;
}

bool GoalCurriculum::observe(double success_rate) {
  reason_.clear();
  if (at_final()) return false;
  const int patience = config_.stages[static_cast<std::size_t>(stage_)].patience;
  if (success_rate > stage_best_) stage_best_ = success_rate, since_best_ = 0;
  else ++since_best_;
  if (success_rate >= advance_at()) reason_ = "threshold";
  else if (patience > 0 && since_best_ >= patience) reason_ = "patience";
  else return false;
  ++stage_;
  stage_best_ = -1;
  since_best_ = 0;
  return true;
}

json GoalCurriculum::state() const {
  json stages = json::array();
  for (int s = 0; s <= final_stage(); ++s) stages.push_back(goals_of(s).to_json());
  return {{"stage", stage_}, {"stage_best", stage_best_}, {"since_best", since_best_},
          {"stages", stages}};
}

void GoalCurriculum::restore(const json& state, const std::string& source) {
  const json mine = this->state();
  if (!state.is_object() || !state.contains("stage") || !state["stage"].is_number_integer() ||
      !state.contains("stages"))
    throw RunError(source + ": the curriculum state is damaged");
  if (state["stages"] != mine["stages"])
    throw RunError(source + ": written by a curriculum of other stages (" +
                   state["stages"].dump() + ") than this run's (" + mine["stages"].dump() +
                   "); resume with the same curriculum.stages and env.task goals");
  const int s = state["stage"].get<int>();
  if (s < 0 || s > final_stage())
    throw RunError(source + ": curriculum stage " + std::to_string(s) + " out of 0.." +
                   std::to_string(final_stage()));
  stage_ = s;
  // Written before patience existed: the stage's record starts afresh.
  stage_best_ = state.value("stage_best", -1.0);
  since_best_ = state.value("since_best", 0);
}

}  // namespace reorient
