// An interactive rollout (`sim.interactive`, docs/interactive_contract.md): one env stepped by a
// trained policy of any method while a person changes its goal, resets, pauses or steps it.
// The session is the engine; the job kind (interactive_jobs.h) paces it in real time, feeds it
// the controls that reach the job and publishes what it shows.
//
// Why a session differs from an evaluation episode:
//  * the goal is the user's: a goal set by hand stays after it is reached (the task would draw
//    the next one) and after a drop's reset, until the user sets another;
//  * no time-out and no success cap (the episode lasts until a drop or a reset control);
//  * the policy sees a goal change at once: the env is observed again after every change made
//    between steps (EnvPool::observe), so the first action after a control already reads it.
// A "success" is reported once per goal: the first step within the task's tolerance.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <optional>
#include <string>

#include "engine/core/config.h"
#include "engine/core/run_context.h"
#include "engine/geometry/so3.h"
#include "engine/jobs/loaded_policy.h"
#include "engine/jobs/policy_env.h"
#include "engine/jobs/policy_jobs.h"
#include "engine/scene/sim_viewer.h"

namespace reorient {

/// Where the live view looks from (offsets from p_ref, sim_viewer.h).
enum class SessionView { kOblique, kFront, kSide, kTop };
REORIENT_ENUM_NAMES(SessionView, {SessionView::kOblique, "oblique"}, {SessionView::kFront, "front"},
                    {SessionView::kSide, "side"}, {SessionView::kTop, "top"})
std::array<double, 3> view_offset(SessionView view);

/// One command of the session's control channel (the body of POST /api/jobs/{id}/controls).
struct SessionControl {
  enum class Action { kSetGoal, kReset, kPause, kResume, kStep, kSpeed, kView };
  enum class Goal { kQuaternion, kAxisAngle, kRandom };
  Action action = Action::kPause;
  Goal goal = Goal::kRandom;
  so3::Quat quaternion = so3::Quat::Identity();  ///< kQuaternion: unit
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< kAxisAngle: unit, world frame
  double angle = 0;                                 ///< kAxisAngle: rad
  bool relative = false;  ///< the rotation is applied to the object's current orientation
  int steps = 1;          ///< kStep
  double factor = 1;      ///< kSpeed
  SessionView view = SessionView::kOblique;

  /// The normalised body (what the server stores and answers).
  json to_json() const;
};
REORIENT_ENUM_NAMES(SessionControl::Action, {SessionControl::Action::kSetGoal, "set_goal"},
                    {SessionControl::Action::kReset, "reset"},
                    {SessionControl::Action::kPause, "pause"},
                    {SessionControl::Action::kResume, "resume"},
                    {SessionControl::Action::kStep, "step"},
                    {SessionControl::Action::kSpeed, "speed"},
                    {SessionControl::Action::kView, "view"})

/// Limits of the controls (and of the config's speed).
inline constexpr double kMinSpeed = 0.05, kMaxSpeed = 8.0;
inline constexpr int kMaxStepsPerControl = 600;

/// Parses a control body. Throws ConfigError naming the member ("action", "quaternion",
/// "axis", "angle", "steps", "factor", "name", or an unknown member). A quaternion is
/// normalised; one whose norm is outside [0.5, 2] (or not finite) is refused as a likely
/// mistake rather than silently rescaled.
SessionControl parse_session_control(const json& body);

struct InteractiveConfig {
  std::string checkpoint;       ///< any method's policy checkpoint
  PolicyEncoderConfig encoder;  ///< "ours": override of the checkpoint's encoder
  std::string object = "rubiks_cube";
  TaskConfig task;  ///< the env's task (what "random" goals and resets draw from)
  std::int64_t seed = 0;
  VisionConfig vision;  ///< ours / student; and the clouds shown for the teacher
  double speed = 1.0;   ///< real-time factor
  double frame_rate = 15;
  double cloud_rate = 2;
  SessionView view = SessionView::kOblique;
  SimViewerConfig viewer;
  double max_duration_s = 1800;
  bool start_paused = false;
  int torch_threads = 1;

  template <class V>
  void visit(V& v) {
    v("checkpoint", checkpoint, "policy checkpoint (teacher, ours or student)",
      Rule().non_empty().path());
    v("encoder", encoder, "\"ours\" policies: the frozen encoder (empty: the policy's own)");
    v("object", object, "library object in the hand");
    v("task", task, "the env's task: what resets and \"random\" goals draw from");
    v("seed", seed, "seed of the env's random streams", Rule().ge(0));
    v("vision", vision, "cameras and clouds (ours / student; shown for every method)");
    v("speed", speed, "real-time factor of the stepping", Rule().ge(kMinSpeed).le(kMaxSpeed));
    v("frame_rate", frame_rate, "live frames per second of wall time", Rule().ge(1).le(60));
    v("cloud_rate", cloud_rate, "cloud snapshots per second of wall time (0 = none)",
      Rule().ge(0).le(10));
    v("view", view, "viewpoint of the live frames");
    v("viewer", viewer, "the live frames' camera and encoding");
    v("max_duration_s", max_duration_s, "the session ends after this long (s)",
      Rule().ge(1).le(86400));
    v("start_paused", start_paused, "start paused (step or resume to move)");
    v("torch_threads", torch_threads, "libtorch threads", Rule().ge(1).le(64));
  }
};

/// What one tick did.
struct TickResult {
  bool stepped = false;
  bool success = false;  ///< first step within tolerance of the current goal
  long goal_steps = 0;   ///< success: steps since that goal was set (or drawn)
  bool dropped = false;  ///< the object fell (the env was reset, the user's goal kept)
};

class InteractiveSession {
 public:
  /// Loads the policy and builds its env and viewer (no viewer without EGL: frames are then
  /// off, with one log line). Throws RunError / ConfigError naming what is wrong.
  InteractiveSession(const InteractiveConfig& config, RunContext& ctx);
  ~InteractiveSession();

  /// Applies a control between steps; returns a line for the log.
  std::string apply(const SessionControl& c);
  /// One policy step unless paused (a pending "step" control steps while paused).
  TickResult tick();

  /// Whether tick() would step.
  bool running() const { return !paused_ || pending_steps_ > 0; }
  bool paused() const { return paused_; }
  double speed() const { return speed_; }
  long ticks() const { return ticks_; }
  long successes() const { return successes_; }
  long drops() const { return drops_; }
  PolicyMethod method() const { return policy_.method(); }
  double policy_dt() const;  ///< seconds of simulated time per tick

  /// d_R between the object and the goal, and the object's distance from p_ref (m).
  double rot_dist() const;
  double goal_dist() const;
  const so3::Quat& goal() const;
  /// ||z_cur - z_goal|| of the frozen encoder ("ours"; nullopt for the other methods).
  std::optional<double> latent_distance();

  /// The live frame (null when there is no viewer).
  std::optional<Snapshot> frame(std::int64_t step);
  /// The current (fused camera) cloud and the goal cloud, as cloud snapshots.
  std::vector<Snapshot> clouds(std::int64_t step);

  const std::string& description() const { return description_; }

 private:
  /// After a change between steps: the user's goal re-applied and the env observed again.
  void refresh(bool keep_user_goal);

  InteractiveConfig config_;
  LoadedPolicy policy_;
  mutable PolicyEnv penv_;  // its pool has no const accessors for what the getters read
  eval::ActFn act_;
  learn::VecStep obs_;
  std::unique_ptr<SimViewer> viewer_;
  std::unique_ptr<VisionObserver> display_;  ///< the teacher's clouds (it reads no cameras)
  std::optional<so3::Quat> user_goal_;
  bool reported_ = false;  ///< the current goal's success was reported
  bool paused_ = false;
  int pending_steps_ = 0;
  double speed_ = 1;
  long ticks_ = 0, successes_ = 0, drops_ = 0;
  long goal_since_ = 0;     ///< tick at which the current goal was set or drawn
  int last_successes_ = 0;  ///< the env's success counter after the last step
  std::string description_;
};

/// sim.interactive's real-time loop: paces `session` at its speed, applies ctx.take_controls()
/// between ticks, publishes frames, clouds and metrics (docs/interactive_contract.md) until the
/// job is asked to stop or max_duration_s passes, then the summary.
void run_interactive(const InteractiveConfig& config, RunContext& ctx);

}  // namespace reorient
