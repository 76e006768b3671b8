// The closed loop of uneven.simulate.simulate, compiled: supports and their
// events, controllers A and B (or a hook for any other controller), zero-order
// hold, torque saturation, joint ranges, failure detection, and the logged
// trajectory. Each piece mirrors its Python reference line for line:
//   integrate_period / rk4_step / _first_crossing  <- uneven.integrate
//   Support (modes, heel strike, impact)           <- uneven.supports
//   control_a / control_b / underactuated_torque   <- uneven.controllers
//   Engine::run                                    <- uneven.simulate.simulate
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

#include "brent.hpp"
#include "planar_chain.hpp"

namespace uneven {

constexpr double EVENT_TIME_TOL = 1e-12;
constexpr int MAX_EVENTS_PER_PERIOD = 100;
constexpr double DBL_EPS = std::numeric_limits<double>::epsilon();

// Why a run stopped; uneven/engine.py turns each into the same SimulationError as the Python engine.
enum FailureCode : int {
  OK = 0,
  STATE_NOT_FINITE = 1,   // index: coordinate, a: value, b: 0 position / 1 velocity
  TORQUE_NOT_FINITE = 2,  // index: joint, a: value
  SINGULAR_A = 3,         // a: sigma_min, b: sigma_max
  SINGULAR_B = 4,         // a: |h_gl|, b: |h_fl1|
  JOINT_LIMIT = 5,        // index: joint, a: angle [rad]
  CHATTERING = 6,         // index: event
  CONTROLLER_STOPPED = 7, // the controller hook said stop (a Python controller raised)
  EVENT_NOT_LOCATED = 8,  // Brent's method did not converge
  DYNAMICS_TERMS = 10,    // index: 0 H, 1 c, 2 g, 3 CoM, 4 CoM velocity became NaN or infinite
  FELL = 9,               // index: criterion (0 foot angle, 1 CoM height, 2 joint speed, 3 torque, 4 contact normal,
                          // 5 contact friction), a: CoM z, b: z(0)
  PLANT_SINGULAR = 11,    // a solve of a moving support's free rows (H_FF) failed, at the period's start
};

struct Failure {
  int code = OK;
  double time = 0.0;
  int index = 0;
  double a = 0.0, b = 0.0;
};

// --- supports -----------------------------------------------------------------
struct Mode {
  bool locked[MAX_NV] = {};
  int event = -1;  // index of this mode's event, -1: none
};

enum EventKind : int { HEEL_STRIKE = 0, SUPPORT_JUMP = 1 };
// a velocity change at a support-motion break larger than this [m/s or rad/s] is an impulsive start
// (uneven.disturbances.support_motion.JUMP_TOL)
constexpr double JUMP_TOL = 1e-12;

struct SupportSpec {
  int kind = 0;  // 0 rotating surface, 1 jointed toe
  double phi_flat = 0.0;
  double heel_length = 0.0;
};

struct EventRecord {
  double time;
  int event;
  int mode_before, mode_after;
  Vec q_before, v_before, q_after, v_after;
  double info[3];  // heel strike: toe_x, heel_z, 1 if on a moving support (else 0); support_jump: coordinate, dv
};

// --- controllers ----------------------------------------------------------------
struct ControllerA {
  double kpx, kdx, kpphi, kdphi, x_gd, phi_d, rank_tol;
  std::vector<double> kdtheta;
  bool projected = false;
};

struct ControllerB {
  double kpx, kdx, kpth2, kdth2, x_gd, th2_d, rank_tol;
  std::vector<double> kdtheta13;
  int knee = 1;
  bool paper_sign = false;
  bool has_landed = false;
  double x_gd_landed = 0.0;
};

// --- disturbances -----------------------------------------------------------------
// A constant world force (fx, fz) [N] on the point (along, normal) [m] of link `link` over [start, stop) [s]
// (uneven.disturbances.push.Push).
struct PushSpec {
  int link;
  double along, normal, fx, fz, start, stop;
  bool active(double t) const { return start <= t && t < stop; }
};

// A prescribed support coordinate (uneven.disturbances.support_motion.Profile): the floor's horizontal
// displacement (coordinate XF) [m] or the deck's tilt (coordinate PHI) [rad], in pieces between its break
// times: a sine's or ramp's start (piece 0: at rest), a csv's first and last times (pieces 0 and 2: at rest at
// its first and last values).
struct SupportMotionSpec {
  int coordinate = XF;
  int shape = 0;  // 0 sine A [sin(omega (t - start) + phase) - sin(phase)], 1 ramp rate (t - start), 2 csv
  double start = 0.0, amplitude = 0.0, omega = 0.0, phase = 0.0, rate = 0.0;
  // csv: scipy's CubicSpline as its piecewise polynomial (.x, .c): on [x_i, x_{i+1}) the cubic with
  // coefficients c[k][i] of d^(3-k), d = t - x_i (row-major 4 x m); `first`, `last`: its values at the ends.
  std::vector<double> x, c;
  double first = 0.0, last = 0.0;

  // Whether s is constant on piece k (before a sine's or ramp's start; outside a csv's times) (Profile.at_rest).
  bool at_rest(int k) const { return shape == 2 ? k != 1 : k == 0; }
  std::vector<double> breaks() const {
    if (shape == 2) return {x.front(), x.back()};
    return {start};
  }
  // The piece at t (the number of breaks at or before t).
  int piece(double t) const {
    int n = 0;
    for (double b : breaks()) n += b <= t;
    return n;
  }
  // Displacement, velocity and acceleration at t [s] on piece `k` (Profile.at).
  void at(double t, int k, double& s, double& sd, double& sdd) const {
    if (shape == 2) {
      if (k != 1) {
        s = k == 0 ? first : last;
        sd = sdd = 0.0;
        return;
      }
      spline(t, s, sd, sdd);
      return;
    }
    if (k == 0) {
      s = sd = sdd = 0.0;
      return;
    }
    const double tau = t - start;
    if (shape == 1) {
      s = rate * tau;
      sd = rate;
      sdd = 0.0;
      return;
    }
    const double arg = omega * tau + phase;
    const double a = amplitude, w = omega;
    s = a * (std::sin(arg) - std::sin(phase));
    sd = a * w * std::cos(arg);
    sdd = -a * w * w * std::sin(arg);
  }
  // scipy.interpolate.PPoly evaluation (its interval search, extrapolating from the end intervals, and its
  // power sums: derivative nu sums c[3-p] z prefactor over the powers p >= nu).
  void spline(double t, double& s, double& sd, double& sdd) const {
    const int m = static_cast<int>(x.size()) - 1;
    int i;
    if (t < x[0]) i = 0;
    else if (t >= x[m]) i = m - 1;
    else i = static_cast<int>(std::upper_bound(x.begin(), x.end(), t) - x.begin()) - 1;
    const double d = t - x[i];
    const double c0 = c[i], c1 = c[m + i], c2 = c[2 * m + i], c3 = c[3 * m + i];
    // nu = 0: c3 + c2 d + c1 d^2 + c0 d^3
    double z = 1.0, r = 0.0;
    r = r + c3 * z * 1.0;
    z *= d;
    r = r + c2 * z * 1.0;
    z *= d;
    r = r + c1 * z * 1.0;
    z *= d;
    r = r + c0 * z * 1.0;
    s = r;
    // nu = 1: c2 + 2 c1 d + 3 c0 d^2
    z = 1.0;
    r = 0.0;
    r = r + c2 * z * 1.0;
    z *= d;
    r = r + c1 * z * 2.0;
    z *= d;
    r = r + c0 * z * 3.0;
    sd = r;
    // nu = 2: 2 c1 + 6 c0 d
    z = 1.0;
    r = 0.0;
    r = r + c1 * z * 2.0;
    z *= d;
    r = r + c0 * z * 6.0;
    sdd = r;
  }
};

// One piece of a control period between break times (uneven.integrate.Segment).
struct Segment {
  double start, length;
  int steps;
  double mid;
  std::vector<double> at;   // the break times at its start (within the tolerance)
  std::vector<int> acting;  // indices of the pushes acting (at its midpoint)
};

// The period [t0, t0 + duration) split at the break times inside it, as uneven.integrate.split_period: the
// same cuts (a break within 1e-9 h of an end is not one), lengths b - a (an unsplit period: its duration) and
// step counts.
inline void split_period(double t0, double duration, int substeps, const std::vector<double>& breaks,
                         std::vector<Segment>& out) {
  const double h = duration / substeps;
  const double end = t0 + duration;
  const double eps = 1e-9 * h;
  std::vector<double> bounds{t0};
  for (double t : breaks)
    if (t0 + eps < t && t < end - eps) bounds.push_back(t);
  std::sort(bounds.begin() + 1, bounds.end());
  bounds.erase(std::unique(bounds.begin() + 1, bounds.end()), bounds.end());
  bounds.push_back(end);
  out.clear();
  for (size_t i = 0; i + 1 < bounds.size(); ++i) {
    const double a = bounds[i], b = bounds[i + 1];
    Segment seg;
    seg.start = a;
    seg.length = bounds.size() == 2 ? duration : b - a;  // unsplit: the period itself, as without breaks
    seg.steps = bounds.size() == 2 ? substeps : std::max(1, static_cast<int>(std::ceil((b - a) / h - 1e-9)));
    seg.mid = 0.5 * (a + b);
    for (double t : breaks)
      if (std::fabs(t - a) <= eps) seg.at.push_back(t);
    std::sort(seg.at.begin(), seg.at.end());
    seg.at.erase(std::unique(seg.at.begin(), seg.at.end()), seg.at.end());
    out.push_back(std::move(seg));
  }
}

// The period split at the pushes' start and stop times (uneven.disturbances.push.segments).
inline void segments(double t0, double duration, int substeps, const std::vector<PushSpec>& pushes,
                     std::vector<Segment>& out) {
  std::vector<double> breaks;
  for (const PushSpec& p : pushes) {
    breaks.push_back(p.start);
    breaks.push_back(p.stop);
  }
  split_period(t0, duration, substeps, breaks, out);
  for (Segment& seg : out)
    for (size_t j = 0; j < pushes.size(); ++j)
      if (pushes[j].active(seg.mid)) seg.acting.push_back(static_cast<int>(j));
}

// What a controller sees at a sample (ControlInput).
struct Sample {
  int k;
  double t;
  const Vec* q;
  const Vec* v;
  int mode;
  const Mat* H;
  const Vec* nle;
  const Vec* grav;
  double com_x, com_xdot;
};

// A controller that is not native: fills tau (n) and returns true, or returns false to stop the run.
using ControllerHook = std::function<bool(const Sample&, double* tau)>;

struct RunSpec {
  std::vector<Link> links;
  SupportSpec support;
  int controller = 0;  // 0: A, 1: B, 2: hook
  ControllerA a;
  ControllerB b;
  std::vector<double> torque_limit, lower, upper;  // per joint; +-inf: none
  int n_periods = 0;
  double period = 0.0;
  int substeps = 16;
  // physical failure criteria (uneven.falls.check), checked on every complete row
  bool falls = false;
  double phi_min = 0.0, phi_max = 0.0, com_height_fraction = 0.0, max_joint_speed = 0.0;
  std::vector<double> max_torque;  // per joint; inf on a joint with a torque limit
  double min_normal_force = 0.0;   // a passive contact's normal force below this pulls [N]
  double mu = 1.0;                 // friction coefficient of the passive contacts [-]
  bool sole_cop = false;           // the flat foot: also the toe's and the heel's share each
  std::vector<PushSpec> pushes;    // forces on link points (J^T f)
  bool floor_frame = false;        // a native controller sees the state in the moving floor's frame
  std::vector<SupportMotionSpec> motions;  // at most one per coordinate (XF, PHI)
  double x_f0 = 0.0;               // the support's pinned contact [m]
  double motion_tol = 0.0;         // break-time tolerance [s] (SupportMotion.tol)
  double gravity = GRAVITY;        // [m/s^2] along -z
};

// Output rows (row-major arrays owned by the caller, n_periods + 1 rows).
struct RunOutput {
  double* q;
  double* v;
  double* tau;
  double* tau_cmd;
  double* com_x;
  double* com_xdot;
  int* mode;
  double* contact = nullptr;  // (rows x 4): normal, tangential, toe normal, heel normal [N] (uneven.supports.contact)
  int rows = 0;
  Failure failure;
  std::vector<EventRecord> events;
};

class Engine {
 public:
  explicit Engine(const RunSpec& spec) : spec_(spec), chain_(spec.links, spec.gravity) {
    nv_ = chain_.nv();
    n_ = nv_ - NB;
    Mode first;
    first.locked[XF] = true;
    if (spec.support.kind == 1) {
      first.event = HEEL_STRIKE;
      Mode flat;
      flat.locked[XF] = true;
      flat.locked[PHI] = true;
      modes_ = {first, flat};
    } else {
      modes_ = {first};
    }
    pieces_.assign(spec.motions.size(), 0);
  }

  int nv() const { return nv_; }
  const PlanarChain& chain() const { return chain_; }

  // Replace mode `mode`'s locked coordinates (tests: a chain with nothing locked).
  void set_locked(int mode, const std::vector<int>& locked) {
    for (int i = 0; i < MAX_NV; ++i) modes_[mode].locked[i] = false;
    for (int i : locked) modes_[mode].locked[i] = true;
  }

  // --- support motion (rheonomic constraints; uneven.disturbances.support_motion) -------------------
  bool moving() const { return !spec_.motions.empty(); }
  // The reference of a prescribed coordinate (SupportMotion.origin): x_f0, or phi_flat for the foot lock.
  double origin(int coord) const { return coord == XF ? spec_.x_f0 : spec_.support.phi_flat; }
  // Profile i's (s, s', s'') at t on the current segment's piece (MotionOnSegment).
  void motion_at(int i, double t, double& s, double& sd, double& sdd) const {
    spec_.motions[i].at(t, pieces_[i], s, sd, sdd);
  }
  // Every profile on its piece at t (tests; advance() sets the pieces of each segment's midpoint).
  void set_pieces(double t) {
    for (size_t i = 0; i < spec_.motions.size(); ++i) pieces_[i] = spec_.motions[i].piece(t);
  }
  // Whether every coordinate `mode` prescribes is at rest at displacement 0 at t (MotionOnSegment.still).
  bool still(int mode, double t) const {
    for (size_t i = 0; i < spec_.motions.size(); ++i) {
      const int idx = spec_.motions[i].coordinate;
      if (!modes_[mode].locked[idx]) continue;
      if (!spec_.motions[i].at_rest(pieces_[i])) return false;
      double s, sd, sdd;
      motion_at(int(i), t, s, sd, sdd);
      if (s != 0.0) return false;
    }
    return true;
  }
  // The prescribed entries of (q, v) at their exact values at t (MotionOnSegment.exact).
  void exact(Vec& q, Vec& v, int mode, double t) const {
    for (size_t i = 0; i < spec_.motions.size(); ++i) {
      const int idx = spec_.motions[i].coordinate;
      if (!modes_[mode].locked[idx]) continue;
      double s, sd, sdd;
      motion_at(int(i), t, s, sd, sdd);
      q[idx] = origin(idx) + s;
      v[idx] = sd;
    }
  }
  // v+ = v- + dv with dv_C = target_C - v_C, dv_F = -H_FF^-1 H_FC dv_C (C: the locked coordinates);
  // impulse = (H dv) (supports.impact.prescribed_impact). H is Hw_ at the configuration.
  void prescribed_impact(const bool* locked, const Vec& v, const Vec& target, Vec& v_plus, Vec& impulse) {
    Vec dv = Vec::Zero(nv_);
    for (int i = 0; i < nv_; ++i)
      if (locked[i]) dv[i] = target[i] - v[i];
    Vec rhs = Vec::Zero(nv_);
    for (int i = 0; i < nv_; ++i) {
      if (locked[i]) continue;
      double sum = 0.0;
      for (int j = 0; j < nv_; ++j)
        if (locked[j]) sum += Hw_(i, j) * dv[j];
      rhs[i] = sum;
    }
    if (!solve_free(Hw_, rhs, locked, nv_)) singular_ = true;  // numpy's solve raises: the period fails
    for (int i = 0; i < nv_; ++i)
      if (!locked[i]) dv[i] = -rhs[i];
    v_plus = v + dv;
    for (int i = 0; i < nv_; ++i)
      if (locked[i]) v_plus[i] = target[i];
    impulse = Hw_ * dv;
  }
  // The impulsive start of the motion at the start of `seg` (MotionOnSegment.jump): every coordinate the mode
  // locks with a break there whose exact velocity differs from v by more than JUMP_TOL jumps; one support_jump
  // event each. A smaller difference only sets the exact velocity (no impulse, no event).
  void jump(const Vec& q, Vec& v, int mode, const Segment& seg, std::vector<EventRecord>& events) {
    if (seg.at.empty() || seg.start <= spec_.motion_tol) return;
    Vec target = v;
    int jumped[NB], n_jumped = 0;
    double dvs[NB];
    for (size_t i = 0; i < spec_.motions.size(); ++i) {
      const SupportMotionSpec& m = spec_.motions[i];
      const int idx = m.coordinate;
      bool here = false;
      for (double b : m.breaks()) here = here || std::fabs(b - seg.start) <= spec_.motion_tol;
      if (!modes_[mode].locked[idx] || !here) continue;
      double s, sd, sdd;
      motion_at(int(i), seg.start, s, sd, sdd);
      target[idx] = sd;
      if (std::fabs(sd - v[idx]) > JUMP_TOL) {
        jumped[n_jumped] = idx;
        dvs[n_jumped++] = sd - v[idx];
      }
    }
    if (n_jumped == 0) {
      v = target;
      return;
    }
    chain_.kinematics(q.data(), v.data(), kin_);
    chain_.mass_matrix(kin_, Hw_);
    Vec v_plus, impulse;
    prescribed_impact(modes_[mode].locked, v, target, v_plus, impulse);
    for (int j = 0; j < n_jumped; ++j) {
      EventRecord rec;
      rec.time = seg.start;
      rec.event = SUPPORT_JUMP;
      rec.mode_before = rec.mode_after = mode;
      rec.q_before = rec.q_after = q;
      rec.v_before = v;
      rec.v_after = v_plus;
      rec.info[0] = jumped[j];
      rec.info[1] = dvs[j];
      rec.info[2] = 0.0;
      events.push_back(rec);
    }
    v = v_plus;
  }

  // --- dynamics -----------------------------------------------------------------
  // Accelerations at (q, v) and time t: H_FF a_F = tau_F - nle_F - H_FP a_P, a_P = s''(t), a_L = 0. A coordinate
  // at rest on its piece is an ordinary lock; with none moving, the plain locked dynamics (as without motion).
  void accel(const Vec& q, const Vec& v, int mode, const Vec& tau_full, double t, Vec& a) {
    chain_.kinematics(q.data(), v.data(), kin_);
    chain_.mass_matrix(kin_, Hw_);
    chain_.bias(kin_, nle_w_, nullptr);
    if (acting_.empty()) {
      a = tau_full - nle_w_;
    } else {  // pushes: tau + sum J^T f (PinocchioPlant.advance)
      fw_ = tau_full;
      for (int j : acting_) {
        const PushSpec& p = spec_.pushes[j];
        chain_.add_point_force(kin_, p.link, p.along, p.normal, p.fx, p.fz, fw_);
      }
      a = fw_ - nle_w_;
    }
    double ap[NB] = {0.0, 0.0};
    bool has[NB] = {false, false}, any = false;
    for (size_t i = 0; i < spec_.motions.size(); ++i) {
      const int idx = spec_.motions[i].coordinate;
      if (!modes_[mode].locked[idx] || spec_.motions[i].at_rest(pieces_[i])) continue;
      double s, sd;
      motion_at(int(i), t, s, sd, ap[idx]);
      has[idx] = any = true;
    }
    if (!any) {
      solve_free(Hw_, a, modes_[mode].locked, nv_);
      return;
    }
    for (int idx : {XF, PHI})
      if (has[idx]) a -= Hw_.col(idx) * ap[idx];
    if (!solve_free(Hw_, a, modes_[mode].locked, nv_)) singular_ = true;  // numpy's solve raises: the period fails
    for (int idx : {XF, PHI})
      if (has[idx]) a[idx] = ap[idx];
  }

  // One RK4 step of length h from time t (stage times t, t + h/2, t + h/2, t + h).
  void rk4_step(const Vec& q, const Vec& v, int mode, const Vec& tau, double h, double t, Vec& qn, Vec& vn) {
    accel(q, v, mode, tau, t, a1_);
    q2_ = q + 0.5 * h * v;
    v2_ = v + 0.5 * h * a1_;
    accel(q2_, v2_, mode, tau, t + 0.5 * h, a2_);
    q3_ = q + 0.5 * h * v2_;
    v3_ = v + 0.5 * h * a2_;
    accel(q3_, v3_, mode, tau, t + 0.5 * h, a3_);
    q4_ = q + h * v3_;
    v4_ = v + h * a3_;
    accel(q4_, v4_, mode, tau, t + h, a4_);
    qn = q + (h / 6.0) * (v + 2.0 * v2_ + 2.0 * v3_ + v4_);
    vn = v + (h / 6.0) * (a1_ + 2.0 * a2_ + 2.0 * a3_ + a4_);
  }

  // --- the support's event --------------------------------------------------------
  // The heel-strike guard at time t, in the floor's frame on a moving support: (q[phi] - s_tilt(t)) - phi_flat.
  double guard(int event, const Vec& q, const Vec&, double t) const {
    (void)event;  // HEEL_STRIKE
    double phi = q[PHI];
    for (size_t i = 0; i < spec_.motions.size(); ++i)
      if (spec_.motions[i].coordinate == PHI) {
        double s, sd, sdd;
        motion_at(int(i), t, s, sd, sdd);
        phi -= s;
      }
    return phi - spec_.support.phi_flat;
  }
  static bool crossed(int direction, double before, double after) {
    if (direction >= 0 && before < 0.0 && 0.0 <= after) return true;
    return direction <= 0 && before > 0.0 && 0.0 >= after;
  }
  static int direction(int event) { return (void)event, +1; }

  // Inelastic heel impact with the toe pin holding (rows x_f and heel z); the foot locks.
  void reset(int event, const Vec& q, const Vec& v, double t, Vec& q_after, Vec& v_after, int& mode_after,
             double* info) {
    (void)event;
    info[2] = 0.0;
    // on a support that has moved (or moves): locks at the exact velocities; else the support's own impact
    if (moving() && !still(1, t)) return moving_impact(q, v, t, q_after, v_after, mode_after, info);
    q_after = q;
    q_after[PHI] = spec_.support.phi_flat;
    const double ang = M_PI - spec_.support.phi_flat;
    const double bx = spec_.support.heel_length * std::cos(ang), bz = spec_.support.heel_length * std::sin(ang);
    const double phi = q_after[PHI];
    chain_.kinematics(q_after.data(), v.data(), kin_);
    chain_.mass_matrix(kin_, Hw_);
    const int m = nv_ + 2;
    using MatK = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, MAX_NV + 2, MAX_NV + 2>;
    using VecK = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, MAX_NV + 2, 1>;
    MatK K = MatK::Zero(m, m);
    K.topLeftCorner(nv_, nv_) = Hw_;
    Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, MAX_NV> J = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, MAX_NV>::Zero(2, nv_);
    J(0, XF) = 1.0;
    J(1, PHI) = bx * std::cos(phi) - bz * std::sin(phi);
    K.block(0, nv_, nv_, 2) = -J.transpose();
    K.block(nv_, 0, 2, nv_) = J;
    VecK rhs = VecK::Zero(m);
    rhs.head(nv_) = Hw_ * v;
    VecK sol = K.partialPivLu().solve(rhs);
    v_after = sol.head(nv_);
    info[0] = sol[nv_];
    info[1] = sol[nv_ + 1];
    mode_after = 1;
  }

  // Heel strike on a moving support (MotionOnSegment._event's reset): the flat mode's locks at their values
  // (phi_flat; the prescribed ones exact at t) and their exact velocities (s'(t) if prescribed, else 0), the
  // free ones by prescribed_impact at the new configuration; impulses p = H dv: toe_x = p[x_f],
  // heel_z = -p[phi] / heel_length (normal to the deck).
  void moving_impact(const Vec& q, const Vec& v, double t, Vec& q_after, Vec& v_after, int& mode_after,
                     double* info) {
    mode_after = 1;
    q_after = q;
    q_after[PHI] = spec_.support.phi_flat;
    Vec target = Vec::Zero(nv_);
    exact(q_after, target, mode_after, t);
    chain_.kinematics(q_after.data(), v.data(), kin_);
    chain_.mass_matrix(kin_, Hw_);
    Vec impulse;
    prescribed_impact(modes_[mode_after].locked, v, target, v_after, impulse);
    info[0] = impulse[XF];
    info[1] = spec_.support.heel_length != 0.0 ? -impulse[PHI] / spec_.support.heel_length
                                               : std::numeric_limits<double>::quiet_NaN();
    info[2] = 1.0;
  }

  // --- integrate_period ---------------------------------------------------------------
  bool check_finite(double t, const Vec& q, const Vec& v, Failure& f) const {
    for (int which = 0; which < 2; ++which) {
      const Vec& x = which == 0 ? q : v;
      for (int i = 0; i < nv_; ++i)
        if (!std::isfinite(x[i])) {
          f = {STATE_NOT_FINITE, t, i, x[i], double(which)};
          return false;
        }
    }
    return true;
  }

  // Earliest crossing of the mode's event within a step of length h; false if none.
  bool first_crossing(const Vec& q, const Vec& v, int mode, const Vec& tau, double h, const Vec& q1, const Vec& v1,
                      double& s_out, int& event_out, Failure& f, double t) {
    const int ev = modes_[mode].event;
    if (ev < 0) return false;
    const double g0 = guard(ev, q, v, t), g1 = guard(ev, q1, v1, t + h);
    const int dir = direction(ev);
    if (!crossed(dir, g0, g1)) return false;
    auto g = [&](double s) {
      rk4_step(q, v, mode, tau, s, t, gq_, gv_);
      return guard(ev, gq_, gv_, t + s);
    };
    double s = h;
    if (g1 != 0.0) {
      BrentResult r = brentq(g, 0.0, h, EVENT_TIME_TOL, 4 * DBL_EPS, 200);
      if (!r.converged) {
        f = {EVENT_NOT_LOCATED, t, ev, 0.0, 0.0};
        return false;
      }
      s = r.root;
      if (!crossed(dir, g0, g(s))) s = std::min(s + 2 * EVENT_TIME_TOL, h);
    }
    s_out = s;
    event_out = ev;
    return true;
  }

  // Returns false on failure (f set).
  bool integrate_period(Vec& q, Vec& v, int& mode, const Vec& tau, double t0, double duration, int substeps,
                        std::vector<EventRecord>& events, Failure& f) {
    const double h = duration / substeps;
    double t = t0;
    int n_records = 0;
    for (int k = 0; k < substeps; ++k) {
      const double t_end = t0 + (k + 1) * h;
      double remaining = t_end - t;
      while (remaining > 0.0) {
        rk4_step(q, v, mode, tau, remaining, t, q1_, v1_);
        double s = 0.0;
        int ev = -1;
        f.code = OK;
        const bool hit = first_crossing(q, v, mode, tau, remaining, q1_, v1_, s, ev, f, t);
        if (f.code != OK) return false;
        if (!hit) {
          q = q1_;
          v = v1_;
          break;
        }
        if (n_records >= MAX_EVENTS_PER_PERIOD) {
          f = {CHATTERING, t + s, ev, 0.0, 0.0};
          return false;
        }
        rk4_step(q, v, mode, tau, s, t, qc_, vc_);
        if (!check_finite(t + s, qc_, vc_, f)) return false;
        EventRecord rec;
        rec.time = t + s;
        rec.event = ev;
        rec.mode_before = mode;
        rec.q_before = qc_;
        rec.v_before = vc_;
        int mode_after = mode;
        reset(ev, qc_, vc_, t + s, rec.q_after, rec.v_after, mode_after, rec.info);
        for (int i = 0; i < nv_; ++i)
          if (modes_[mode_after].locked[i]) rec.v_after[i] = 0.0;
        if (moving()) exact(rec.q_after, rec.v_after, mode_after, t + s);
        rec.mode_after = mode_after;
        q = rec.q_after;
        v = rec.v_after;
        mode = mode_after;
        events.push_back(rec);
        ++n_records;
        t += s;
        remaining = t_end - t;
      }
      t = t_end;
      if (moving()) exact(q, v, mode, t);
      if (!check_finite(t, q, v, f)) return false;
    }
    return true;
  }

  // One control period (PinocchioPlant.advance): in one piece without pushes or support motion, else split at
  // their break times (split_period), with the pushes acting at each segment's midpoint and every support
  // profile on the piece of the midpoint, after the impulsive start of any motion at the segment's start.
  bool advance(Vec& q, Vec& v, int& mode, const Vec& tau, double t0, double duration,
               std::vector<EventRecord>& events, Failure& f) {
    if (spec_.pushes.empty() && !moving())
      return integrate_period(q, v, mode, tau, t0, duration, spec_.substeps, events, f);
    // A failed solve of a moving support's free rows (the rheonomic accelerations, an impulsive start, the heel
    // strike on a moving deck) fails the period at its start, as the Python plant's LinAlgError does; its NaN
    // would otherwise be reported by the state check at the end of the substep.
    singular_ = false;
    breaks_.clear();
    for (const PushSpec& p : spec_.pushes) {
      breaks_.push_back(p.start);
      breaks_.push_back(p.stop);
    }
    for (const SupportMotionSpec& m : spec_.motions)
      for (double b : m.breaks()) breaks_.push_back(b);
    split_period(t0, duration, spec_.substeps, breaks_, segs_);
    double t = t0;
    for (const Segment& seg : segs_) {
      acting_.clear();
      for (size_t j = 0; j < spec_.pushes.size(); ++j)
        if (spec_.pushes[j].active(seg.mid)) acting_.push_back(static_cast<int>(j));
      for (size_t i = 0; i < spec_.motions.size(); ++i) pieces_[i] = spec_.motions[i].piece(seg.mid);
      if (moving()) jump(q, v, mode, seg, events);
      const bool ok = !singular_ && integrate_period(q, v, mode, tau, t, seg.length, seg.steps, events, f);
      acting_.clear();
      if (singular_) f = {PLANT_SINGULAR, t0, 0, 0.0, 0.0};
      if (!ok || singular_) return false;
      t += seg.length;
    }
    return true;
  }

  // --- controllers ---------------------------------------------------------------------
  // Exact inverse dynamics for joint accelerations thdd, passive base rows solved (underactuated_torque).
  void underactuated_torque(int mode, const Mat& H, const Vec& nle, const Vec& thdd, Vec& tau) const {
    int passive[NB];
    int np = 0;
    for (int i = 0; i < NB; ++i)
      if (!modes_[mode].locked[i]) passive[np++] = i;
    double a_base[NB] = {0.0, 0.0};
    if (np > 0) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, NB, NB> A(np, np);
      Eigen::Matrix<double, Eigen::Dynamic, 1, 0, NB, 1> r(np);
      for (int a = 0; a < np; ++a) {
        double s = 0.0;
        for (int j = 0; j < n_; ++j) s += H(passive[a], NB + j) * thdd[j];
        r[a] = -(s + nle[passive[a]]);
        for (int b = 0; b < np; ++b) A(a, b) = H(passive[a], passive[b]);
      }
      Eigen::Matrix<double, Eigen::Dynamic, 1, 0, NB, 1> x = A.partialPivLu().solve(r);
      for (int a = 0; a < np; ++a) a_base[passive[a]] = x[a];
    }
    tau.resize(n_);
    for (int j = 0; j < n_; ++j) {
      double s = H(0, NB + j) * a_base[0] + H(1, NB + j) * a_base[1];
      for (int m = 0; m < n_; ++m) s += H(NB + j, NB + m) * thdd[m];
      tau[j] = s + nle[NB + j];
    }
  }

  bool control_a(const Sample& in, Vec& tau, Failure& f) {
    const ControllerA& g = spec_.a;
    const Mat& H = *in.H;
    const Vec& nle = *in.nle;
    Mat2N Hfl = H.block(0, NB, 2, n_);
    Eigen::JacobiSVD<Mat2N> svd(Hfl, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const auto& sig = svd.singularValues();
    const int ns = static_cast<int>(sig.size());
    bool finite = true;
    for (int i = 0; i < ns; ++i) finite = finite && std::isfinite(sig[i]);
    if (!finite || sig[ns - 1] < g.rank_tol * sig[0]) {
      f = {SINGULAR_A, in.t, 0, sig[ns - 1], sig[0]};
      return false;
    }
    // numpy.linalg.pinv: singular values <= 1e-15 * sigma_max are dropped
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 2, 1> inv(ns);
    for (int i = 0; i < ns; ++i) inv[i] = sig[i] > 1e-15 * sig[0] ? 1.0 / sig[i] : 0.0;
    Eigen::Matrix<double, Eigen::Dynamic, 2, 0, MAX_NV, 2> pinv =
        svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
    const Vec& q = *in.q;
    const Vec& v = *in.v;
    const double nu0 = g.kpx * (g.x_gd - in.com_x) - g.kdx * in.com_xdot;
    const double nu1 = g.kpphi * (g.phi_d - q[PHI]) - g.kdphi * v[PHI];
    Vec damping(n_);
    for (int j = 0; j < n_; ++j) damping[j] = g.kdtheta[j] * v[NB + j];
    if (g.projected) {
      Eigen::Vector2d hd = Hfl * damping;
      damping = damping - pinv * hd;
    }
    Eigen::Vector2d r(-H(0, 0) * nu0 + nle[0], H(1, 1) * nu1 + nle[1]);
    Vec thdd = -(pinv * r) - damping;
    tau.resize(n_);
    for (int j = 0; j < n_; ++j) {
      double s = 0.0;
      for (int m = 0; m < n_; ++m) s += H(NB + j, NB + m) * thdd[m];
      tau[j] = H(1, NB + j) * nu1 + s + nle[NB + j];
    }
    return true;
  }

  bool control_b(const Sample& in, Vec& tau, Failure& f) {
    const ControllerB& g = spec_.b;
    const Mat& H = *in.H;
    const Vec& nle = *in.nle;
    const Vec& q = *in.q;
    const Vec& v = *in.v;
    const int k = g.knee;
    const double thdd2 = g.kpth2 * (g.th2_d - q[NB + k]) - g.kdth2 * v[NB + k];
    const bool landed = g.has_landed && modes_[in.mode].locked[PHI];
    const double x_target = landed ? g.x_gd_landed : g.x_gd;
    const double xdd = g.kpx * (x_target - in.com_x) - g.kdx * in.com_xdot;
    double row2 = 0.0, hgl2 = 0.0;
    for (int j = 0; j < n_; ++j) {
      const double h = H(0, NB + j);
      row2 += h * h;
      if (j != k) hgl2 += h * h;
    }
    const double nrow = std::sqrt(row2), nhgl = std::sqrt(hgl2);
    if (!(nhgl >= g.rank_tol * nrow)) {
      f = {SINGULAR_B, in.t, 0, nhgl, nrow};
      return false;
    }
    const double target = g.paper_sign ? -(xdd + H(0, NB + k) * thdd2 + nle[0])
                                       : H(0, 0) * xdd - H(0, NB + k) * thdd2 - nle[0];
    Vec thdd(n_);
    thdd[k] = thdd2;
    int o = 0;
    for (int j = 0; j < n_; ++j) {
      if (j == k) continue;
      thdd[j] = H(0, NB + j) / hgl2 * target - g.kdtheta13[o] * v[NB + j];
      ++o;
    }
    underactuated_torque(in.mode, H, nle, thdd, tau);
    return true;
  }

  // --- the passive contact's force (uneven.supports.contact) -----------------------------------------
  // At the sample t with tau_full held: the accelerations with the pushes acting at t and every support profile
  // on the sample's piece (the left limit; the right one at t = 0), the reaction lambda = H a + nle - tau - J^T f,
  // F_x = lambda[x_f], F_z = M (z_g'' + g) - sum f_z, turned into the tilted floor's normal and tangent; on the
  // flat foot (mode 1) the heel's share -lambda[phi] / heel_length. out: normal, tangential, toe, heel (NaN).
  void contact_force(const Vec& q, const Vec& v, int mode, const Vec& tau_full, double t, double* out) {
    acting_.clear();
    for (size_t j = 0; j < spec_.pushes.size(); ++j)
      if (spec_.pushes[j].active(t)) acting_.push_back(static_cast<int>(j));
    double tilt = 0.0;
    for (size_t i = 0; i < spec_.motions.size(); ++i) {
      const SupportMotionSpec& m = spec_.motions[i];
      pieces_[i] = t <= spec_.motion_tol ? m.piece(t + spec_.motion_tol) : m.piece(t - spec_.motion_tol);
      if (m.coordinate == PHI) {
        double s, sd, sdd;
        m.at(t, pieces_[i], s, sd, sdd);
        tilt = s;
      }
    }
    singular_ = false;
    accel(q, v, mode, tau_full, t, ca_);
    singular_ = false;
    const Vec& force = acting_.empty() ? tau_full : fw_;
    cr_ = Hw_ * ca_ + nle_w_ - force;
    double push_z = 0.0;
    for (int j : acting_) push_z += spec_.pushes[j].fz;
    acting_.clear();
    double c[2], vc[2];
    chain_.com(kin_, c, vc, &Jc_);
    double zdd = 0.0;
    for (int i = 0; i < nv_; ++i) zdd += Jc_(1, i) * ca_[i];
    double centripetal = 0.0;
    for (int i = 0; i < chain_.n_links(); ++i) centripetal += spec_.links[i].mass * kin_.agz[i];
    const double M = chain_.total_mass();
    const double fx = cr_[XF];
    const double fz = M * zdd + centripetal + M * spec_.gravity - push_z;
    const double cs = std::cos(tilt), sn = std::sin(tilt);
    const double normal = -sn * fx + cs * fz, tangential = cs * fx + sn * fz;
    out[0] = normal;
    out[1] = tangential;
    if (spec_.support.kind == 1 && modes_[mode].locked[PHI]) {
      const double heel = -cr_[PHI] / spec_.support.heel_length;
      out[2] = normal - heel;
      out[3] = heel;
    } else {
      out[2] = normal;
      out[3] = std::numeric_limits<double>::quiet_NaN();
    }
  }

  // The contact criterion a row's contact force meets (uneven.falls.check_contact): 4 normal, 5 friction, -1 none.
  int contact_fell(int mode, const double* f) const {
    if (f[0] < spec_.min_normal_force) return 4;
    if (spec_.sole_cop && spec_.support.kind == 1 && modes_[mode].locked[PHI])
      if (f[2] < spec_.min_normal_force || f[3] < spec_.min_normal_force) return 4;
    if (std::isfinite(spec_.mu) && std::fabs(f[1]) > spec_.mu * f[0]) return 5;  // mu = inf: never slips
    return -1;
  }

  // The first failure criterion a complete row meets (uneven.falls.check), -1 if none; NaN meets none.
  int fell(const Vec& q, const Vec& v, double com_z, double height0, const Vec& tau_full) const {
    const double phi = q[PHI];
    if (phi < spec_.phi_min || phi > spec_.phi_max) return 0;
    if (com_z < spec_.com_height_fraction * std::max(height0, 0.0)) return 1;
    double worst = -1.0;
    for (int j = 0; j < n_; ++j) {
      const double s = std::fabs(v[NB + j]);
      if (s > spec_.max_joint_speed && s > worst) worst = s;
    }
    if (worst >= 0.0) return 2;
    for (int j = 0; j < n_; ++j)
      if (std::fabs(tau_full[NB + j]) > spec_.max_torque[j]) return 3;
    return -1;
  }

  // The sample in the moving floor's frame (MeasuredController.floor_frame): x_f at its pinned value and at rest
  // where it is locked, else minus s_x and s_x' on the sample's piece (the left limit at a break, the right one
  // at t = 0); the foot angle stays absolute. The controller's terms and CoM are then those at this state.
  void floor_frame(double t, const Vec& q, const Vec& v, int mode, Vec& qm, Vec& vm) const {
    qm = q;
    vm = v;
    if (modes_[mode].locked[XF]) {
      qm[XF] = spec_.x_f0;
      vm[XF] = 0.0;
      return;
    }
    for (const SupportMotionSpec& m : spec_.motions) {
      if (m.coordinate != XF) continue;
      const int piece = t <= spec_.motion_tol ? m.piece(t + spec_.motion_tol) : m.piece(t - spec_.motion_tol);
      double s, sd, sdd;
      m.at(t, piece, s, sd, sdd);
      qm[XF] -= s;
      vm[XF] -= sd;
    }
  }

  // --- the loop (uneven.simulate.simulate) -------------------------------------------------
  void run(const Vec& q0, const Vec& v0, int mode0, RunOutput& out, const ControllerHook* hook) {
    Vec q = q0, v = v0, tau(n_), tau_full = Vec::Zero(nv_), grav;
    Mat H;
    Vec nle;
    int mode = mode0;
    const int N = spec_.n_periods;
    double height0;  // the first row's CoM height above the contact [m]
    {
      chain_.kinematics(q.data(), v.data(), kin_);
      double c0[2], vc0[2];
      chain_.com(kin_, c0, vc0, nullptr);
      height0 = c0[1];
    }
    out.rows = 0;
    out.failure = Failure();
    for (int k = 0; k <= N; ++k) {
      const double t = k * spec_.period;
      chain_.kinematics(q.data(), v.data(), kin_);
      double c[2], vc[2];
      chain_.com(kin_, c, vc, nullptr);
      for (int i = 0; i < nv_; ++i) {
        out.q[k * nv_ + i] = q[i];
        out.v[k * nv_ + i] = v[i];
      }
      out.com_x[k] = c[0];
      out.com_xdot[k] = vc[0];
      out.mode[k] = mode;
      for (int j = 0; j < n_; ++j) {
        const double th = q[NB + j];
        if (th < spec_.lower[j] || th > spec_.upper[j]) {
          out.failure = {JOINT_LIMIT, t, j, th, 0.0};
          return;
        }
      }
      chain_.mass_matrix(kin_, H);
      chain_.bias(kin_, nle, &grav);
      {
        int bad = -1;
        if (!H.allFinite()) bad = 0;
        else if (!(nle - grav).allFinite()) bad = 1;
        else if (!grav.allFinite()) bad = 2;
        else if (!(std::isfinite(c[0]) && std::isfinite(c[1]))) bad = 3;
        else if (!(std::isfinite(vc[0]) && std::isfinite(vc[1]))) bad = 4;
        if (bad >= 0) {
          out.failure = {DYNAMICS_TERMS, t, bad, 0.0, 0.0};
          return;
        }
      }
      Sample s{k, t, &q, &v, mode, &H, &nle, &grav, c[0], vc[0]};
      if (spec_.floor_frame) {  // a native controller on a moving support sees the floor's frame
        floor_frame(t, q, v, mode, qm_, vm_);
        chain_.kinematics(qm_.data(), vm_.data(), kin_);
        chain_.mass_matrix(kin_, Hm_);
        chain_.bias(kin_, nlem_, &gravm_);
        double cm[2], vcm[2];
        chain_.com(kin_, cm, vcm, nullptr);
        s = Sample{k, t, &qm_, &vm_, mode, &Hm_, &nlem_, &gravm_, cm[0], vcm[0]};
      }
      bool ok;
      if (spec_.controller == 0) {
        ok = control_a(s, tau, out.failure);
      } else if (spec_.controller == 1) {
        ok = control_b(s, tau, out.failure);
      } else {
        tau.resize(n_);
        ok = (*hook)(s, tau.data());
        if (!ok) out.failure = {CONTROLLER_STOPPED, t, 0, 0.0, 0.0};
      }
      if (!ok) return;
      for (int j = 0; j < n_; ++j)
        if (!std::isfinite(tau[j])) {
          out.failure = {TORQUE_NOT_FINITE, t, j, tau[j], 0.0};
          return;
        }
      for (int j = 0; j < n_; ++j) {
        const double lim = spec_.torque_limit[j];
        const double applied = std::min(std::max(tau[j], -lim), lim);
        out.tau_cmd[k * n_ + j] = tau[j];
        out.tau[k * n_ + j] = applied;
        tau_full[NB + j] = applied;
      }
      out.rows = k + 1;
      double* fc = out.contact + 4 * k;
      if (out.contact) contact_force(q, v, mode, tau_full, t, fc);
      if (spec_.falls) {
        int criterion = fell(q, v, c[1], height0, tau_full);
        if (criterion < 0 && out.contact) criterion = contact_fell(mode, fc);
        if (criterion >= 0) {
          out.failure = {FELL, t, criterion, c[1], height0};
          return;
        }
      }
      if (k < N) {
        if (!advance(q, v, mode, tau_full, t, spec_.period, out.events, out.failure)) return;
      }
    }
  }

 private:
  RunSpec spec_;
  PlanarChain chain_;
  int nv_, n_;
  std::vector<Mode> modes_;
  ChainKinematics kin_;
  Mat Hw_;
  Vec qm_, vm_, nlem_, gravm_;
  Mat Hm_;
  bool singular_ = false;    // a solve of a moving support's free rows failed in this period
  std::vector<int> pieces_;   // the piece of each support-motion profile in the segment being integrated
  std::vector<double> breaks_;
  std::vector<int> acting_;  // pushes acting in the segment being integrated
  std::vector<Segment> segs_;
  Vec ca_, cr_;   // the contact force's accelerations and reaction
  Mat2N Jc_;      // the CoM Jacobian there
  Vec fw_, nle_w_, a1_, a2_, a3_, a4_, q2_, v2_, q3_, v3_, q4_, v4_, q1_, v1_, qc_, vc_, gq_, gv_;
};

}  // namespace uneven
