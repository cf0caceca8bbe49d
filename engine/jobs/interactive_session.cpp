#include "engine/jobs/interactive_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <set>
#include <thread>

#include "engine/core/error.h"
#include "engine/core/timer.h"
#include "engine/geometry/cloud_codec.h"
#include "engine/nn/threads.h"

namespace reorient {
namespace {

using Action = SessionControl::Action;
using Goal = SessionControl::Goal;

// --- the control parser ------------------------------------------------------------------

double finite_number(const json& body, const std::string& key) {
  const json& v = body.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw ConfigError(key, "must be a finite number, got " + v.dump().substr(0, 40));
  return v.get<double>();
}

template <std::size_t N>
std::array<double, N> finite_vector(const json& body, const std::string& key) {
  const json& v = body.at(key);
  if (!v.is_array() || v.size() != N)
    throw ConfigError(key, "must be an array of " + std::to_string(N) + " numbers, got " +
                               v.dump().substr(0, 60));
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
      throw ConfigError(key, "element " + std::to_string(i) + " must be a finite number, got " +
                                 v[i].dump().substr(0, 40));
    out[i] = v[i].get<double>();
  }
  return out;
}

/// The members each action takes (besides "action").
const std::set<std::string>& members_of(Action a) {
  static const std::set<std::string> goal = {"quaternion", "axis", "angle", "relative", "random"};
  static const std::set<std::string> none = {};
  static const std::set<std::string> step = {"steps"};
  static const std::set<std::string> speed = {"factor"};
  static const std::set<std::string> view = {"name"};
  switch (a) {
    case Action::kSetGoal:
      return goal;
    case Action::kStep:
      return step;
    case Action::kSpeed:
      return speed;
    case Action::kView:
      return view;
    default:
      return none;
  }
}

std::string join(const std::set<std::string>& s) {
  std::string out;
  for (const auto& m : s) out += (out.empty() ? "" : ", ") + m;
  return out.empty() ? "none" : out;
}

}  // namespace

std::array<double, 3> view_offset(SessionView view) {
  switch (view) {
    case SessionView::kOblique:
      return {0.21, -0.24, 0.20};  // SimViewerConfig's default
    case SessionView::kFront:
      return {0.0, -0.34, 0.10};   // facing the palm from beyond the fingertips
    case SessionView::kSide:
      return {0.34, 0.0, 0.08};
    case SessionView::kTop:
      return {0.0, -0.02, 0.36};   // almost straight down (the camera's up is the world z)
  }
  return {0.21, -0.24, 0.20};
}

SessionControl parse_session_control(const json& body) {
  if (!body.is_object())
    throw ConfigError("", "a control is a JSON object such as {\"action\": \"pause\"}, got " +
                              body.dump().substr(0, 60));
  if (!body.contains("action") || !body["action"].is_string())
    throw ConfigError("action", "required, one of [" + enum_name_join<Action>() + "]");
  SessionControl c;
  c.action = parse_enum<Action>(body["action"].get<std::string>(), "action");
  const auto& known = members_of(c.action);
  for (const auto& [key, value] : body.items())
    if (key != "action" && !known.count(key))
      throw ConfigError(key, "unknown member for action \"" + std::string(enum_name(c.action)) +
                                 "\" (it takes: " + join(known) + ")");
  switch (c.action) {
    case Action::kSetGoal: {
      const bool has_q = body.contains("quaternion");
      const bool has_aa = body.contains("axis") || body.contains("angle");
      const bool has_random = body.contains("random");
      if (int(has_q) + int(has_aa) + int(has_random) != 1)
        throw ConfigError(has_q || has_aa || has_random ? "quaternion" : "action",
                          "set_goal takes exactly one of \"quaternion\" [w, x, y, z], \"axis\" "
                          "[x, y, z] with \"angle\" (rad), or \"random\": true");
      if (body.contains("relative")) {
        if (!body["relative"].is_boolean())
          throw ConfigError("relative", "must be true or false");
        c.relative = body["relative"].get<bool>();
      }
      if (has_random) {
        if (!body["random"].is_boolean() || !body["random"].get<bool>())
          throw ConfigError("random", "must be true (or left out)");
        if (c.relative) throw ConfigError("relative", "does not apply to a random goal");
        c.goal = Goal::kRandom;
      } else if (has_q) {
        const auto q = finite_vector<4>(body, "quaternion");
        const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (n < 0.5 || n > 2.0)
          throw ConfigError("quaternion", "must be a unit quaternion [w, x, y, z] (it is "
                                          "normalised), got norm " + std::to_string(n));
        c.goal = Goal::kQuaternion;
        c.quaternion = so3::Quat(q[0] / n, q[1] / n, q[2] / n, q[3] / n);
      } else {
        if (!body.contains("axis")) throw ConfigError("axis", "required with \"angle\"");
        if (!body.contains("angle")) throw ConfigError("angle", "required with \"axis\" (rad)");
        const auto a = finite_vector<3>(body, "axis");
        const Eigen::Vector3d axis(a[0], a[1], a[2]);
        if (axis.norm() < 1e-9) throw ConfigError("axis", "must not be zero");
        c.angle = finite_number(body, "angle");
        if (std::abs(c.angle) > 2 * M_PI)
          throw ConfigError("angle", "must be within [-2 pi, 2 pi] rad, got " +
                                         std::to_string(c.angle));
        c.goal = Goal::kAxisAngle;
        c.axis = axis.normalized();
      }
      break;
    }
    case Action::kStep:
      if (body.contains("steps")) {
        const json& s = body["steps"];
        if (!s.is_number_integer() || s.get<long long>() < 1 ||
            s.get<long long>() > kMaxStepsPerControl)
          throw ConfigError("steps", "must be an integer in [1, " +
                                         std::to_string(kMaxStepsPerControl) + "], got " +
                                         s.dump().substr(0, 40));
        c.steps = s.get<int>();
      }
      break;
    case Action::kSpeed:
      if (!body.contains("factor")) throw ConfigError("factor", "required (real-time factor)");
      c.factor = finite_number(body, "factor");
      if (c.factor < kMinSpeed || c.factor > kMaxSpeed)
        throw ConfigError("factor", "must be in [" + std::to_string(kMinSpeed) + ", " +
                                        std::to_string(kMaxSpeed) + "], got " +
                                        std::to_string(c.factor));
      break;
    case Action::kView:
      if (!body.contains("name") || !body["name"].is_string())
        throw ConfigError("name", "required, one of [" + enum_name_join<SessionView>() + "]");
      c.view = parse_enum<SessionView>(body["name"].get<std::string>(), "name");
      break;
    default:
      break;
  }
  return c;
}

json SessionControl::to_json() const {
  json j = {{"action", enum_name(action)}};
  switch (action) {
    case Action::kSetGoal:
      if (goal == Goal::kRandom) {
        j["random"] = true;
        break;
      }
      if (goal == Goal::kQuaternion) {
        const auto q = so3::to_wxyz(quaternion);
        j["quaternion"] = {q[0], q[1], q[2], q[3]};
      } else {
        j["axis"] = {axis.x(), axis.y(), axis.z()};
        j["angle"] = angle;
      }
      j["relative"] = relative;
      break;
    case Action::kStep:
      j["steps"] = steps;
      break;
    case Action::kSpeed:
      j["factor"] = factor;
      break;
    case Action::kView:
      j["name"] = enum_name(view);
      break;
    default:
      break;
  }
  return j;
}

// --- the session ---------------------------------------------------------------------------

InteractiveSession::InteractiveSession(const InteractiveConfig& config, RunContext& ctx)
    : config_(config) {
  nn::set_torch_threads(config.torch_threads);
  policy_ = load_any_policy(config.checkpoint, config.encoder.checkpoint, config.vision,
                            {config.object}, ctx);
  EnvPoolConfig env;
  env.task = config.task;
  env.task.object = config.object;
  env.task.max_consecutive_success = 0;  // no success cap
  env.task.episode_length = 1 << 30;     // and no time-out: the user resets
  env.num_envs = 1;
  env.threads = 1;
  env.seed = config.seed;
  env.actor_layout = policy_.method() == PolicyMethod::kTeacher
                         ? parse_enum<ActorLayout>(
                               policy_.meta.value("actor_layout", std::string("teacher")),
                               "checkpoint (its actor_layout)")
                         : ActorLayout::kProprio;
  penv_ = make_policy_env(policy_.method(), env, policy_.inputs.vision, policy_.inputs.encoder,
                          policy_.inputs.encoder_path, "config.task");
  policy_.check(penv_);
  act_ = policy_.actions(penv_);
  obs_ = penv_.env().reset();
  viewer_ = SimViewer::create(penv_.pool().task(), config.viewer, ctx);
  if (viewer_) viewer_->set_offset(view_offset(config.view));
  if (policy_.method() == PolicyMethod::kTeacher && config.cloud_rate > 0) {
    VisionConfig shown = config.vision;
    if (shown.num_points == 0) shown.num_points = 1024;
    display_ = std::make_unique<VisionObserver>(penv_.pool().task(), 1, shown,
                                                static_cast<std::uint64_t>(config.seed) + 17,
                                                "config.vision");
  }
  paused_ = config.start_paused;
  speed_ = config.speed;
  last_successes_ = penv_.pool().env(0).successes();
  description_ = std::string("policy ") + enum_name(policy_.method()) + " (" + config.checkpoint +
                 "), " + config.object + ", frames " +
                 (viewer_ ? viewer_->description() : std::string("off (no EGL)"));
}

InteractiveSession::~InteractiveSession() = default;

double InteractiveSession::policy_dt() const {
  const TaskConfig& t = penv_.pool().task().config();
  return t.dt * t.decimation;
}

const so3::Quat& InteractiveSession::goal() const { return penv_.pool().env(0).goal(); }

double InteractiveSession::rot_dist() const {
  const EnvData& e = penv_.pool().env(0);
  return so3::geodesic(e.world().object_rotation().normalized(), e.goal());
}

double InteractiveSession::goal_dist() const {
  const EnvData& e = penv_.pool().env(0);
  return (e.world().object_position() - penv_.pool().task().p_ref()).norm();
}

void InteractiveSession::refresh(bool keep_user_goal) {
  if (keep_user_goal && user_goal_) penv_.pool().env(0).set_goal(*user_goal_);
  if (!reported_) goal_since_ = ticks_;
  obs_ = penv_.observe();
  last_successes_ = penv_.pool().env(0).successes();
}

std::string InteractiveSession::apply(const SessionControl& c) {
  EnvData& env = penv_.pool().env(0);
  char line[200];
  switch (c.action) {
    case Action::kSetGoal: {
      const so3::Quat q_obj = env.world().object_rotation().normalized();
      so3::Quat g;
      if (c.goal == Goal::kRandom)
        g = penv_.pool().task().sample_goal(env.rng(), q_obj);
      else {
        const so3::Quat r = c.goal == Goal::kQuaternion ? c.quaternion
                                                         : so3::from_axis_angle(c.axis, c.angle);
        g = c.relative ? r * q_obj : r;
      }
      user_goal_ = g.normalized();
      reported_ = false;
      refresh(true);
      const auto w = so3::to_wxyz(*user_goal_);
      std::snprintf(line, sizeof line,
                    "goal set: wxyz (%.3f, %.3f, %.3f, %.3f), %.3f rad from the object", w[0],
                    w[1], w[2], w[3], rot_dist());
      return line;
    }
    case Action::kReset:
      obs_ = penv_.env().reset();
      reported_ = false;
      refresh(true);
      return user_goal_ ? "reset: a new episode, the goal kept" : "reset: a new episode";
    case Action::kPause:
      paused_ = true;
      pending_steps_ = 0;
      return "paused";
    case Action::kResume:
      paused_ = false;
      pending_steps_ = 0;
      return "resumed";
    case Action::kStep:
      paused_ = true;
      pending_steps_ = c.steps;
      return "paused, stepping " + std::to_string(c.steps);
    case Action::kSpeed:
      speed_ = c.factor;
      std::snprintf(line, sizeof line, "speed %.2fx real time", speed_);
      return line;
    case Action::kView:
      if (viewer_) viewer_->set_offset(view_offset(c.view));
      return std::string("view ") + enum_name(c.view);
  }
  return "";
}

TickResult InteractiveSession::tick() {
  TickResult r;
  if (!running()) return r;
  if (paused_) --pending_steps_;
  torch::Tensor a;
  {
    torch::NoGradGuard no_grad;
    std::optional<torch::Generator> mean;  // the policy's mean, as the protocol
    a = act_(obs_, mean);
  }
  learn::VecStep s = penv_.env().step(a);
  ++ticks_;
  r.stepped = true;
  if (s.terminated[0].item<bool>() || s.truncated[0].item<bool>()) {
    // The object fell (or the simulator faulted): the pool began a new episode.
    r.dropped = true;
    ++drops_;
    obs_ = std::move(s);
    reported_ = false;
    refresh(true);
    return r;
  }
  const int succ = penv_.pool().env(0).successes();
  if (succ > last_successes_) {
    if (!reported_) {
      r.success = true;
      r.goal_steps = ticks_ - goal_since_;
      ++successes_;
    }
    last_successes_ = succ;
    if (user_goal_) {
      // The task drew its next goal; the user's stays.
      reported_ = true;
      obs_ = std::move(s);
      refresh(true);
      return r;
    }
    reported_ = false;  // the task's next goal is a new one
    goal_since_ = ticks_;
  }
  obs_ = std::move(s);
  return r;
}

std::optional<double> InteractiveSession::latent_distance() {
  nn::PointNet2Encoder& enc = policy_.inputs.encoder;
  if (policy_.method() != PolicyMethod::kOurs || !enc || !obs_.clouds.defined()) return std::nullopt;
  torch::NoGradGuard no_grad;
  const torch::Tensor z =
      enc->forward(torch::cat({obs_.clouds.current.slice(0, 0, 1), obs_.clouds.goal.slice(0, 0, 1)}));
  return (z[0] - z[1]).norm().item<double>();
}

std::optional<Snapshot> InteractiveSession::frame(std::int64_t step) {
  if (!viewer_) return std::nullopt;
  return viewer_->snapshot(penv_.pool().env(0), "live", step);
}

std::vector<Snapshot> InteractiveSession::clouds(std::int64_t step) {
  torch::Tensor current, mask, goal;
  if (obs_.clouds.defined()) {
    current = obs_.clouds.current[0];
    mask = obs_.clouds.current_mask[0];
    goal = obs_.clouds.goal[0];
  } else if (display_) {
    const VisionBatch b = display_->observe({&penv_.pool().env(0)});
    current = b.current[0];
    mask = b.current_mask[0];
    goal = b.goal[0];
  } else {
    return {};
  }
  auto cloud = [](const torch::Tensor& rows, const torch::Tensor& keep) {
    const torch::Tensor r = keep.defined() ? rows.index({keep.to(torch::kBool)}) : rows;
    const torch::Tensor c = r.contiguous().to(torch::kFloat32);
    PointCloud pc(static_cast<std::size_t>(c.size(0)));
    std::copy(c.data_ptr<float>(), c.data_ptr<float>() + c.numel(), pc.data());
    return pc;
  };
  const PointCloud cur = cloud(current, mask), gl = cloud(goal, torch::Tensor());
  std::vector<Snapshot> out;
  out.push_back({Snapshot::Kind::kCloud, "live_current", step, "application/x-reorient-cloud",
                 encode_clouds({&cur})});
  out.push_back({Snapshot::Kind::kCloud, "live_goal", step, "application/x-reorient-cloud",
                 encode_clouds({&gl})});
  return out;
}

// --- the real-time loop ------------------------------------------------------------------------

void run_interactive(const InteractiveConfig& config, RunContext& ctx) {
  using Clock = std::chrono::steady_clock;
  InteractiveSession session(config, ctx);
  ctx.log("sim.interactive: " + session.description());
  const auto start = Clock::now();
  auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  const double frame_period = 1.0 / config.frame_rate;
  const double cloud_period = config.cloud_rate > 0 ? 1.0 / config.cloud_rate : 0.0;
  double next_tick = 0, last_frame = -1e9, last_cloud = -1e9;
  long frames = 0, controls = 0, bad_controls = 0;
  double frame_s = 0, tick_s = 0;
  // A frame right after a control (its goal marker, a new view) and after the first step that
  // follows it (the hand's first reaction).
  bool frame_now = true, frame_after_step = false;
  std::deque<std::pair<double, long>> recent;  // (time, ticks) over the last second
  auto publish = [&](double now) {
    const Stopwatch sw;
    if (auto f = session.frame(session.ticks())) {
      ctx.snapshot(*f);
      ++frames;
    }
    frame_s += sw.seconds();
    const std::int64_t t = session.ticks();
    ctx.metric(t, "rot_dist", session.rot_dist());
    ctx.metric(t, "goal_dist", session.goal_dist());
    if (auto z = session.latent_distance()) ctx.metric(t, "latent_distance", *z);
    // The goal (world frame, w >= 0) for the dashboard's gizmo to show.
    const auto g = so3::to_wxyz(so3::canonical(session.goal()));
    ctx.metric(t, "goal_qw", g[0]);
    ctx.metric(t, "goal_qx", g[1]);
    ctx.metric(t, "goal_qy", g[2]);
    ctx.metric(t, "goal_qz", g[3]);
    ctx.metric(t, "successes", double(session.successes()));
    ctx.metric(t, "drops", double(session.drops()));
    ctx.metric(t, "paused", session.paused() ? 1.0 : 0.0);
    ctx.metric(t, "speed", session.speed());
    recent.emplace_back(now, session.ticks());
    while (recent.size() > 2 && now - recent.front().first > 1.0) recent.pop_front();
    const double span = now - recent.front().first;
    const long stepped = session.ticks() - recent.front().second;
    ctx.metric(t, "speed_achieved", span > 0 ? stepped * session.policy_dt() / span : 0.0);
    char msg[120];
    std::snprintf(msg, sizeof msg, "%s, tick %lld, d_R %.3f rad",
                  session.paused() ? "paused" : "running", static_cast<long long>(t),
                  session.rot_dist());
    ctx.progress(std::min(1.0, now / config.max_duration_s), msg);
    last_frame = now;
  };
  while (!ctx.should_stop()) {
    double now = seconds();
    if (now >= config.max_duration_s) break;
    for (const json& m : ctx.take_controls()) {
      const std::int64_t id = m.value("id", std::int64_t(0));
      try {
        const SessionControl c = parse_session_control(m.at("control"));
        const std::string what = session.apply(c);
        ctx.metric(session.ticks(), "control_applied", double(id));
        ctx.log("control " + std::to_string(id) + " at tick " + std::to_string(session.ticks()) +
                ": " + what);
        ++controls;
        if (c.action == SessionControl::Action::kSpeed || c.action == SessionControl::Action::kResume)
          next_tick = seconds();
        frame_now = true;
        frame_after_step = true;
      } catch (const std::exception& e) {  // validated by the server; a stale or hand-made one
        ++bad_controls;
        ctx.log("control " + std::to_string(id) + " ignored: " + e.what());
      }
    }
    now = seconds();
    bool stepped = false;
    if (session.running() && now >= next_tick) {
      const Stopwatch sw;
      const TickResult r = session.tick();
      tick_s += sw.seconds();
      stepped = r.stepped;
      if (r.success) {
        char line[160];
        std::snprintf(line, sizeof line, "success at tick %ld: within %.3f rad of the goal, %ld "
                      "steps after it was set", session.ticks(), config.task.success_tolerance,
                      r.goal_steps);
        ctx.log(line);
      }
      if (r.dropped) ctx.log("drop at tick " + std::to_string(session.ticks()) +
                             ": the object fell, a new episode began (the goal kept)");
      const double period = session.policy_dt() / session.speed();
      next_tick += period;
      if (next_tick < now - 0.1) next_tick = now;  // behind: do not try to catch up
    }
    now = seconds();
    if (frame_now || (stepped && frame_after_step) || now - last_frame >= frame_period) {
      publish(now);
      if (stepped) frame_after_step = false;
      frame_now = false;
    }
    if (cloud_period > 0 && now - last_cloud >= cloud_period) {
      for (const Snapshot& s : session.clouds(session.ticks())) ctx.snapshot(s);
      last_cloud = now;
    }
    // Sleep until the next tick or frame, but poll the controls at least every 10 ms.
    double wake = std::min(last_frame + frame_period, now + 0.010);
    if (session.running()) wake = std::min(wake, next_tick);
    const double wait = wake - seconds();
    if (wait > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
  }
  json summary = {{"method", enum_name(session.method())},
                  {"checkpoint", config.checkpoint},
                  {"object", config.object},
                  {"ticks", session.ticks()},
                  {"seconds", seconds()},
                  {"controls_applied", controls},
                  {"controls_ignored", bad_controls},
                  {"successes", session.successes()},
                  {"drops", session.drops()},
                  {"frames", frames},
                  {"mean_frame_ms", frames ? 1e3 * frame_s / frames : 0.0},
                  {"mean_tick_ms", session.ticks() ? 1e3 * tick_s / session.ticks() : 0.0},
                  {"stopped", ctx.should_stop()}};
  ctx.summary(summary);
  ctx.progress(1.0, ctx.should_stop() ? "stopped" : "ended after max_duration_s");
}

}  // namespace reorient
