// Benchmark (not a test): cost of one forward-dynamics evaluation of the planar chain in C++,
// generic pinocchio::aba (the model uneven.model.planar builds: PX + unaligned revolutes about -y)
// against the compiled engine's planar kernel (cpp/planar_chain.hpp), on the rotating-surface
// robot (Table 1) with x_f held. Build and run with `python benchmarks/bench_kernel.py`.
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>

#include "planar_chain.hpp"

namespace pin = pinocchio;

int main() {
  // Table 1: mass [kg], length [m], com [m], inertia [kg m^2]
  const std::vector<uneven::Link> links = {
      {0.616, 0.0092, 0.0281, 0.000518}, {1.498, 0.2, 0.1001, 0.00258},
      {3.386, 0.145, 0.1001, 0.009723}, {1.575, 0.217, 0.0529, 0.006609}};
  // Pinocchio's model of the chain with x_f fixed (the pivot mode): revolutes about -y
  pin::Model model;
  model.gravity.linear(Eigen::Vector3d(0, 0, -9.81));
  pin::JointIndex parent = 0;
  pin::SE3 placement = pin::SE3::Identity();
  for (const auto& l : links) {
    parent = model.addJoint(parent, pin::JointModelRevoluteUnaligned(Eigen::Vector3d(0, -1, 0)), placement, "j");
    model.appendBodyToJoint(parent, pin::Inertia(l.mass, Eigen::Vector3d(l.com, 0, 0),
                                                 Eigen::Matrix3d::Identity() * l.inertia));
    placement = pin::SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(l.length, 0, 0));
  }
  pin::Data data(model);
  uneven::PlanarChain chain(links);
  const int nv = chain.nv();
  std::mt19937 gen(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int N = 200000;
  std::vector<Eigen::VectorXd> qs, vs, taus;
  for (int i = 0; i < 64; ++i) {
    qs.push_back(Eigen::VectorXd::NullaryExpr(model.nq, [&]() { return u(gen); }));
    vs.push_back(Eigen::VectorXd::NullaryExpr(model.nv, [&]() { return u(gen); }));
    taus.push_back(Eigen::VectorXd::NullaryExpr(model.nv, [&]() { return u(gen); }));
  }
  double sink = 0.0, max_diff = 0.0;
  auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < N; ++i) {
    pin::aba(model, data, qs[i % 64], vs[i % 64], taus[i % 64]);
    sink += data.ddq[0];
  }
  auto t1 = std::chrono::steady_clock::now();
  uneven::ChainKinematics k;
  uneven::Mat H;
  uneven::Vec nle, a(nv), q(nv), v(nv);
  bool locked[uneven::MAX_NV] = {true};
  auto t2 = std::chrono::steady_clock::now();
  for (int i = 0; i < N; ++i) {
    const int j = i % 64;
    q[0] = 0.0;
    v[0] = 0.0;
    for (int c = 0; c < model.nv; ++c) {
      q[c + 1] = qs[j][c];
      v[c + 1] = vs[j][c];
      a[c + 1] = taus[j][c];
    }
    a[0] = 0.0;
    chain.kinematics(q.data(), v.data(), k);
    chain.mass_matrix(k, H);
    chain.bias(k, nle, nullptr);
    a -= nle;
    uneven::solve_free(H, a, locked, nv);
    sink += a[1];
  }
  auto t3 = std::chrono::steady_clock::now();
  for (int j = 0; j < 64; ++j) {  // the two agree
    pin::aba(model, data, qs[j], vs[j], taus[j]);
    q[0] = v[0] = a[0] = 0.0;
    for (int c = 0; c < model.nv; ++c) q[c + 1] = qs[j][c], v[c + 1] = vs[j][c], a[c + 1] = taus[j][c];
    chain.kinematics(q.data(), v.data(), k);
    chain.mass_matrix(k, H);
    chain.bias(k, nle, nullptr);
    a -= nle;
    uneven::solve_free(H, a, locked, nv);
    for (int c = 0; c < model.nv; ++c)
      max_diff = std::max(max_diff, std::abs(a[c + 1] - data.ddq[c]) / std::max(1.0, data.ddq.cwiseAbs().maxCoeff()));
  }
  const double us_aba = std::chrono::duration<double, std::micro>(t1 - t0).count() / N;
  const double us_planar = std::chrono::duration<double, std::micro>(t3 - t2).count() / N;
  std::printf("forward dynamics, rotating-surface robot (4 moving links), %d evaluations each:\n", N);
  std::printf("  pinocchio::aba (generic, C++):   %.3f us\n", us_aba);
  std::printf("  planar kernel (cpp/):             %.3f us  (%.1fx faster)\n", us_planar, us_aba / us_planar);
  std::printf("  max relative difference:          %.1e   (checksum %.3g)\n", max_diff, sink);
  return 0;
}
