// Python bindings of the compiled engine (module uneven._engine), via nanobind.
// uneven/engine.py is the only caller; it documents the arguments.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <stdexcept>
#include <string>

#include "engine.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using uneven::Vec;

using Array = nb::ndarray<double, nb::numpy, nb::c_contig, nb::device::cpu>;
using InArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using OutArray = nb::ndarray<double, nb::c_contig, nb::device::cpu>;
using OutInt = nb::ndarray<int32_t, nb::c_contig, nb::device::cpu>;

namespace {

std::vector<uneven::Link> to_links(const std::vector<std::vector<double>>& table) {
  std::vector<uneven::Link> links;
  for (const auto& row : table) {
    if (row.size() != 4 && row.size() != 5)
      throw std::invalid_argument("a link is (mass, length, com, inertia[, com_normal])");
    links.push_back({row[0], row[1], row[2], row[3], row.size() == 5 ? row[4] : 0.0});
  }
  if (links.size() < 2 || static_cast<int>(links.size()) + 1 > uneven::MAX_NV)
    throw std::invalid_argument("the compiled engine takes 2 to " + std::to_string(uneven::MAX_NV - 1) + " links");
  return links;
}

Vec to_vec(const InArray& a, int n, const char* what) {
  if (a.ndim() != 1 || static_cast<int>(a.shape(0)) != n)
    throw std::invalid_argument(std::string(what) + " must have length " + std::to_string(n));
  Vec v(n);
  for (int i = 0; i < n; ++i) v[i] = a.data()[i];
  return v;
}

Array new_array(std::initializer_list<size_t> shape) {
  size_t size = 1;
  for (size_t s : shape) size *= s;
  double* data = new double[size];
  nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  return Array(data, shape, owner);
}

Array from_vec(const Vec& v) {
  Array a = new_array({static_cast<size_t>(v.size())});
  for (int i = 0; i < v.size(); ++i) a.data()[i] = v[i];
  return a;
}

Array from_mat(const uneven::Mat& m) {
  Array a = new_array({static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())});
  for (int i = 0; i < m.rows(); ++i)
    for (int j = 0; j < m.cols(); ++j) a.data()[i * m.cols() + j] = m(i, j);
  return a;
}

std::tuple<Array, Array, Array> terms(const std::vector<std::vector<double>>& table, const InArray& q,
                                      const InArray& v) {
  uneven::PlanarChain chain(to_links(table));
  const int nv = chain.nv();
  Vec qv = to_vec(q, nv, "q"), vv = to_vec(v, nv, "v");
  uneven::ChainKinematics k;
  chain.kinematics(qv.data(), vv.data(), k);
  uneven::Mat H;
  Vec nle, g;
  chain.mass_matrix(k, H);
  chain.bias(k, nle, &g);
  return {from_mat(H), from_vec(nle), from_vec(g)};
}

Array forward_dynamics(const std::vector<std::vector<double>>& table, const InArray& q, const InArray& v,
                       const InArray& tau, const std::vector<int>& locked) {
  uneven::PlanarChain chain(to_links(table));
  const int nv = chain.nv();
  Vec qv = to_vec(q, nv, "q"), vv = to_vec(v, nv, "v"), a = to_vec(tau, nv, "tau");
  bool lock[uneven::MAX_NV] = {};
  for (int i : locked) {
    if (i < 0 || i >= nv) throw std::invalid_argument("locked index out of range");
    lock[i] = true;
  }
  uneven::ChainKinematics k;
  chain.kinematics(qv.data(), vv.data(), k);
  uneven::Mat H;
  Vec nle;
  chain.mass_matrix(k, H);
  chain.bias(k, nle, nullptr);
  a -= nle;
  if (!uneven::solve_free(H, a, lock, nv)) throw std::runtime_error("inertia matrix is not positive definite");
  return from_vec(a);
}

std::tuple<Array, Array, Array> com(const std::vector<std::vector<double>>& table, const InArray& q,
                                    const InArray& v) {
  uneven::PlanarChain chain(to_links(table));
  const int nv = chain.nv();
  Vec qv = to_vec(q, nv, "q"), vv = to_vec(v, nv, "v");
  uneven::ChainKinematics k;
  chain.kinematics(qv.data(), vv.data(), k);
  double c[2], vc[2];
  uneven::Mat2N J;
  chain.com(k, c, vc, &J);
  Vec cv(2), vcv(2);
  cv << c[0], c[1];
  vcv << vc[0], vc[1];
  uneven::Mat Jm = J;
  return {from_vec(cv), from_vec(vcv), from_mat(Jm)};
}

template <class T>
T get(const nb::dict& d, const char* key) {
  if (!d.contains(key)) throw std::invalid_argument(std::string("engine spec lacks ") + key);
  return nb::cast<T>(d[key]);
}

// Pushes as rows (link, along, normal, fx, fz, start, stop).
std::vector<uneven::PushSpec> to_pushes(const std::vector<std::vector<double>>& rows, int n_links) {
  std::vector<uneven::PushSpec> out;
  for (const auto& r : rows) {
    if (r.size() != 7) throw std::invalid_argument("a push is (link, along, normal, fx, fz, start, stop)");
    const int link = static_cast<int>(r[0]);
    if (link < 0 || link >= n_links || static_cast<double>(link) != r[0])
      throw std::invalid_argument("a push's link is a link index");
    out.push_back({link, r[1], r[2], r[3], r[4], r[5], r[6]});
  }
  return out;
}

Array link_point_jacobian(const std::vector<std::vector<double>>& table, const InArray& q, int link, double along,
                          double normal) {
  uneven::PlanarChain chain(to_links(table));
  const int nv = chain.nv();
  if (link < 0 || link >= chain.n_links()) throw std::invalid_argument("link index out of range");
  Vec qv = to_vec(q, nv, "q"), vv = Vec::Zero(nv);
  uneven::ChainKinematics k;
  chain.kinematics(qv.data(), vv.data(), k);
  uneven::Mat2N J;
  chain.link_point_jacobian(k, link, along, normal, J);
  uneven::Mat Jm = J;
  return from_mat(Jm);
}

std::vector<std::tuple<double, int, std::vector<int>>> segments(double t0, double duration, int substeps,
                                                                 const std::vector<std::vector<double>>& pushes) {
  std::vector<uneven::Segment> segs;
  uneven::segments(t0, duration, substeps, to_pushes(pushes, uneven::MAX_NV), segs);
  std::vector<std::tuple<double, int, std::vector<int>>> out;
  for (const auto& s : segs) out.emplace_back(s.length, s.steps, s.acting);
  return out;
}

std::vector<std::tuple<double, double, int, double, std::vector<double>>> split_period(
    double t0, double duration, int substeps, const std::vector<double>& breaks) {
  std::vector<uneven::Segment> segs;
  uneven::split_period(t0, duration, substeps, breaks, segs);
  std::vector<std::tuple<double, double, int, double, std::vector<double>>> out;
  for (const auto& s : segs) out.emplace_back(s.start, s.length, s.steps, s.mid, s.at);
  return out;
}

// One control period of the engine's integrator (segments, pushes, events) with `locked` held and no support
// event: the physics checks of tests/test_compiled_kernel.py.
std::tuple<Array, Array> advance(const std::vector<std::vector<double>>& table, const InArray& q, const InArray& v,
                                 const InArray& tau, const std::vector<int>& locked, double t0, double duration,
                                 int substeps, const std::vector<std::vector<double>>& pushes, double gravity) {
  uneven::RunSpec spec;
  spec.links = to_links(table);
  spec.substeps = substeps;
  spec.gravity = gravity;
  spec.pushes = to_pushes(pushes, static_cast<int>(spec.links.size()));
  uneven::Engine engine(spec);
  const int nv = engine.nv();
  for (int i : locked)
    if (i < 0 || i >= nv) throw std::invalid_argument("locked index out of range");
  engine.set_locked(0, locked);
  Vec qv = to_vec(q, nv, "q"), vv = to_vec(v, nv, "v"), tv = to_vec(tau, nv, "tau");
  int mode = 0;
  std::vector<uneven::EventRecord> events;
  uneven::Failure f;
  if (!engine.advance(qv, vv, mode, tv, t0, duration, events, f))
    throw std::runtime_error("the integration failed (code " + std::to_string(f.code) + ")");
  return {from_vec(qv), from_vec(vv)};
}

uneven::SupportMotionSpec to_motion(const nb::dict& m) {
  uneven::SupportMotionSpec sm;
  sm.coordinate = get<int>(m, "coordinate");
  sm.shape = get<int>(m, "shape");
  if ((sm.coordinate != uneven::XF && sm.coordinate != uneven::PHI) || sm.shape < 0 || sm.shape > 2)
    throw std::invalid_argument("a support motion has coordinate 0 (x_f) or 1 (phi) and shape 0, 1 or 2");
  sm.start = get<double>(m, "start");
  sm.amplitude = get<double>(m, "amplitude");
  sm.omega = get<double>(m, "omega");
  sm.phase = get<double>(m, "phase");
  sm.rate = get<double>(m, "rate");
  if (sm.shape == 2) {
    sm.x = get<std::vector<double>>(m, "x");
    sm.c = get<std::vector<double>>(m, "c");
    sm.first = get<double>(m, "first");
    sm.last = get<double>(m, "last");
    if (sm.x.size() < 2 || sm.c.size() != 4 * (sm.x.size() - 1))
      throw std::invalid_argument("a csv support motion needs breakpoints x (>= 2) and 4 x (len(x) - 1) c");
  }
  return sm;
}

std::tuple<int, double, double, double> motion_at(const nb::dict& m, double t) {
  const uneven::SupportMotionSpec sm = to_motion(m);
  const int k = sm.piece(t);
  double s, sd, sdd;
  sm.at(t, k, s, sd, sdd);
  return {k, s, sd, sdd};
}

// The engine's accelerations at (q, v, t) with `locked` held and the support motions prescribing the locked
// coordinates they name (each on its piece at t): the kernel checks of tests/test_compiled_kernel.py.
Array accel(const std::vector<std::vector<double>>& table, const InArray& q, const InArray& v, const InArray& tau,
            const std::vector<int>& locked, double t, const nb::list& motions) {
  uneven::RunSpec spec;
  spec.links = to_links(table);
  for (const nb::handle& h : motions) spec.motions.push_back(to_motion(nb::cast<nb::dict>(h)));
  uneven::Engine engine(spec);
  const int nv = engine.nv();
  for (int i : locked)
    if (i < 0 || i >= nv) throw std::invalid_argument("locked index out of range");
  engine.set_locked(0, locked);
  engine.set_pieces(t);
  Vec qv = to_vec(q, nv, "q"), vv = to_vec(v, nv, "v"), tv = to_vec(tau, nv, "tau"), a;
  engine.accel(qv, vv, 0, tv, t, a);
  return from_vec(a);
}

uneven::RunSpec to_spec(const nb::dict& d) {
  uneven::RunSpec s;
  s.links = to_links(get<std::vector<std::vector<double>>>(d, "links"));
  const size_t n = s.links.size() - 1;
  s.support.kind = get<int>(d, "support_kind");
  s.support.phi_flat = get<double>(d, "phi_flat");
  s.support.heel_length = get<double>(d, "heel_length");
  s.controller = get<int>(d, "controller");
  if (s.controller == 0) {
    nb::dict a = get<nb::dict>(d, "a");
    s.a.kpx = get<double>(a, "kpx");
    s.a.kdx = get<double>(a, "kdx");
    s.a.kpphi = get<double>(a, "kpphi");
    s.a.kdphi = get<double>(a, "kdphi");
    s.a.x_gd = get<double>(a, "x_gd");
    s.a.phi_d = get<double>(a, "phi_d");
    s.a.rank_tol = get<double>(a, "rank_tol");
    s.a.kdtheta = get<std::vector<double>>(a, "kdtheta");
    s.a.projected = get<bool>(a, "projected");
    if (s.a.kdtheta.size() != n) throw std::invalid_argument("kdtheta needs one value per joint");
  } else if (s.controller == 1) {
    nb::dict b = get<nb::dict>(d, "b");
    s.b.kpx = get<double>(b, "kpx");
    s.b.kdx = get<double>(b, "kdx");
    s.b.kpth2 = get<double>(b, "kpth2");
    s.b.kdth2 = get<double>(b, "kdth2");
    s.b.x_gd = get<double>(b, "x_gd");
    s.b.th2_d = get<double>(b, "th2_d");
    s.b.rank_tol = get<double>(b, "rank_tol");
    s.b.kdtheta13 = get<std::vector<double>>(b, "kdtheta13");
    s.b.knee = get<int>(b, "knee");
    s.b.paper_sign = get<bool>(b, "paper_sign");
    s.b.has_landed = get<bool>(b, "has_landed");
    s.b.x_gd_landed = get<double>(b, "x_gd_landed");
    if (s.b.kdtheta13.size() + 1 != n || s.b.knee < 0 || s.b.knee >= static_cast<int>(n))
      throw std::invalid_argument("kdtheta13 needs n - 1 values and knee a joint index");
  } else if (s.controller != 2) {
    throw std::invalid_argument("controller is 0 (A), 1 (B) or 2 (hook)");
  }
  s.torque_limit = get<std::vector<double>>(d, "torque_limit");
  s.lower = get<std::vector<double>>(d, "lower");
  s.upper = get<std::vector<double>>(d, "upper");
  if (s.torque_limit.size() != n || s.lower.size() != n || s.upper.size() != n)
    throw std::invalid_argument("torque_limit, lower and upper need one value per joint");
  s.n_periods = get<int>(d, "n_periods");
  s.period = get<double>(d, "period");
  s.substeps = get<int>(d, "substeps");
  if (s.n_periods < 0 || !(s.period > 0.0) || s.substeps < 1) throw std::invalid_argument("bad timing");
  s.falls = get<bool>(d, "falls");
  if (s.falls) {
    s.phi_min = get<double>(d, "phi_min");
    s.phi_max = get<double>(d, "phi_max");
    s.com_height_fraction = get<double>(d, "com_height_fraction");
    s.max_joint_speed = get<double>(d, "max_joint_speed");
    s.max_torque = get<std::vector<double>>(d, "max_torque");
    if (s.max_torque.size() != n) throw std::invalid_argument("max_torque needs one value per joint");
    s.min_normal_force = get<double>(d, "min_normal_force");
    s.mu = get<double>(d, "mu");
    s.sole_cop = get<bool>(d, "sole_cop");
  }
  if (d.contains("motions")) {
    for (const nb::handle& h : nb::cast<nb::list>(d["motions"])) s.motions.push_back(to_motion(nb::cast<nb::dict>(h)));
    s.x_f0 = get<double>(d, "x_f0");
    s.motion_tol = get<double>(d, "motion_tol");
    s.floor_frame = get<bool>(d, "floor_frame");
  }
  if (d.contains("pushes"))
    s.pushes = to_pushes(get<std::vector<std::vector<double>>>(d, "pushes"), static_cast<int>(s.links.size()));
  return s;
}

double* rows_of(OutArray& a, size_t rows, size_t cols, const char* what) {
  const bool ok = (cols == 0 && a.ndim() == 1 && a.shape(0) == rows) ||
                  (cols > 0 && a.ndim() == 2 && a.shape(0) == rows && a.shape(1) == cols);
  if (!ok) throw std::invalid_argument(std::string("output array ") + what + " has the wrong shape");
  return a.data();
}

using EventTuple = std::tuple<double, int, int, int, std::vector<double>, std::vector<double>, std::vector<double>,
                              std::vector<double>, double, double, double>;

std::vector<double> as_list(const Vec& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

std::tuple<int, std::tuple<int, double, int, double, double>, std::vector<EventTuple>> run(
    const nb::dict& spec_dict, const InArray& q0, const InArray& v0, int mode0, OutArray q, OutArray v,
    OutArray tau, OutArray tau_cmd, OutArray com_x, OutArray com_xdot, OutInt mode, OutArray contact,
    nb::object hook) {
  uneven::RunSpec spec = to_spec(spec_dict);
  uneven::Engine engine(spec);
  const int nv = engine.nv(), n = nv - uneven::NB;
  const size_t rows = spec.n_periods + 1;
  uneven::RunOutput out;
  out.q = rows_of(q, rows, nv, "q");
  out.v = rows_of(v, rows, nv, "v");
  out.tau = rows_of(tau, rows, n, "tau");
  out.tau_cmd = rows_of(tau_cmd, rows, n, "tau_cmd");
  out.com_x = rows_of(com_x, rows, 0, "com_x");
  out.com_xdot = rows_of(com_xdot, rows, 0, "com_xdot");
  if (mode.ndim() != 1 || mode.shape(0) != rows) throw std::invalid_argument("output array mode has the wrong shape");
  out.mode = mode.data();
  out.contact = rows_of(contact, rows, 4, "contact");
  Vec qs = to_vec(q0, nv, "q0"), vs = to_vec(v0, nv, "v0");
  if (mode0 < 0 || mode0 > (spec.support.kind == 1 ? 1 : 0)) throw std::invalid_argument("bad initial mode");
  const bool has_hook = !hook.is_none();
  if (spec.controller == 2 && !has_hook) throw std::invalid_argument("controller 2 needs a hook");
  uneven::ControllerHook fn = [&hook, nv, n](const uneven::Sample& s, double* tau_out) -> bool {
    nb::gil_scoped_acquire gil;
    Array H = from_mat(*s.H), nle = from_vec(*s.nle), g = from_vec(*s.grav);
    Array qa = from_vec(*s.q), va = from_vec(*s.v);
    nb::object result = hook(s.k, s.t, qa, va, s.mode, H, nle, g, s.com_x, s.com_xdot);
    if (result.is_none()) return false;
    auto arr = nb::cast<nb::ndarray<const double, nb::c_contig, nb::device::cpu>>(result);
    if (arr.ndim() != 1 || static_cast<int>(arr.shape(0)) != n)
      throw std::invalid_argument("the controller hook must return n joint torques");
    for (int j = 0; j < n; ++j) tau_out[j] = arr.data()[j];
    (void)nv;
    return true;
  };
  {
    nb::gil_scoped_release release;
    engine.run(qs, vs, mode0, out, has_hook ? &fn : nullptr);
  }
  std::vector<EventTuple> events;
  for (const auto& e : out.events)
    events.emplace_back(e.time, e.event, e.mode_before, e.mode_after, as_list(e.q_before), as_list(e.v_before),
                        as_list(e.q_after), as_list(e.v_after), e.info[0], e.info[1], e.info[2]);
  const auto& f = out.failure;
  return {out.rows, {f.code, f.time, f.index, f.a, f.b}, events};
}

}  // namespace

NB_MODULE(_engine, m) {
  m.doc() = "uneven's compiled engine: the closed loop of uneven.simulate in one call (see uneven.engine)";
  m.attr("MAX_NV") = uneven::MAX_NV;
  m.def("terms", &terms, "links"_a, "q"_a, "v"_a, "H, nle = c + g and g of the planar chain at (q, v)");
  m.def("forward_dynamics", &forward_dynamics, "links"_a, "q"_a, "v"_a, "tau"_a, "locked"_a,
        "accelerations with the locked coordinates held");
  m.def("com", &com, "links"_a, "q"_a, "v"_a, "CoM (x, z), its velocity and its Jacobian (2 x nv)");
  m.def("link_point_jacobian", &link_point_jacobian, "links"_a, "q"_a, "link"_a, "along"_a, "normal"_a,
        "Jacobian (2 x nv) of the world (x, z) velocity of a point of a link, given in the link frame");
  m.def("split_period", &split_period, "t0"_a, "duration"_a, "substeps"_a, "breaks"_a,
        "a control period split at break times: (start, length, steps, mid, breaks at its start)");
  m.def("segments", &segments, "t0"_a, "duration"_a, "substeps"_a, "pushes"_a,
        "a control period split at the pushes' start and stop: (length, steps, acting push indices)");
  m.def("advance", &advance, "links"_a, "q"_a, "v"_a, "tau"_a, "locked"_a, "t0"_a, "duration"_a, "substeps"_a,
        "pushes"_a, "gravity"_a, "one period of the engine's integrator with `locked` held (no support event)");
  m.def("motion_at", &motion_at, "motion"_a, "t"_a,
        "a support-motion profile at t: (piece, s, s', s'') [m or rad, per s, per s^2]");
  m.def("accel", &accel, "links"_a, "q"_a, "v"_a, "tau"_a, "locked"_a, "t"_a, "motions"_a,
        "the engine's accelerations with `locked` held, the support motions prescribing theirs");
  m.def("run", &run, "spec"_a, "q0"_a, "v0"_a, "mode0"_a, "q"_a, "v"_a, "tau"_a, "tau_cmd"_a, "com_x"_a,
        "com_xdot"_a, "mode"_a, "contact"_a, "hook"_a.none(),
        "one whole run (contact: the passive contact's force per row); returns (rows, failure, events)");
  m.attr("CONTACT_FORCE") = true;  // run() fills the contact force (an extension without it is older)
}
