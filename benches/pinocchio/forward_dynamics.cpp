// Pinocchio's forward dynamics of one arm, time per call, for scripts/bench_pinocchio.sh.
//
//   forward_dynamics MODEL.txt --q a,b,.. --qd .. --tau .. [--iterations N] [--repeats R]
//
// MODEL.txt is the pinocchio::Model that benches/pinocchio/arms.py saves (the UR10 of
// tests/python/pinocchio_arms.py, or Pinocchio's reading of a URDF that our side loads
// too), so this program and the Python routes use the very same model; --q is Pinocchio's
// configuration (nq values). Pinocchio is used header-only (without
// PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION), so every algorithm is compiled here with the
// script's flags (-O3 -march=native), not with the ones the wheel's library was built with.
//
// For each route prints `qdd ROUTE v1 .. vN` (its result at the given state, which the
// script cross-checks) and `time ROUTE MIN_NS MEDIAN_NS` (per call, over R repeats of N
// back-to-back calls).

#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace
{
  // Like benchmark::DoNotOptimize: the compiler must assume the memory behind `p` is read
  // and written here, so calls with unchanged inputs are neither hoisted nor dropped.
  inline void opaque(const void * p)
  {
    asm volatile("" : : "g"(p) : "memory");
  }

  struct Options
  {
    std::string model_path;
    std::string q, qd, tau;
    int iterations = 1000;
    int repeats = 201;
  };

  Options parse_options(int argc, char ** argv)
  {
    if (argc < 2)
      throw std::runtime_error(
        "usage: forward_dynamics MODEL.txt --q .. --qd .. --tau .. [--iterations N] [--repeats R]");
    Options options;
    options.model_path = argv[1];
    for (int k = 2; k < argc; k += 2)
    {
      const std::string flag = argv[k];
      if (k + 1 >= argc)
        throw std::runtime_error(flag + " needs a value");
      const std::string value = argv[k + 1];
      if (flag == "--q")
        options.q = value;
      else if (flag == "--qd")
        options.qd = value;
      else if (flag == "--tau")
        options.tau = value;
      else if (flag == "--iterations")
        options.iterations = std::stoi(value);
      else if (flag == "--repeats")
        options.repeats = std::stoi(value);
      else
        throw std::runtime_error("unknown argument " + flag);
    }
    if (options.iterations < 1 || options.repeats < 1)
      throw std::runtime_error("--iterations and --repeats must be positive");
    return options;
  }

  Eigen::VectorXd parse_vector(const std::string & text, Eigen::Index size, const char * flag)
  {
    std::vector<double> values;
    std::stringstream stream(text);
    std::string item;
    while (std::getline(stream, item, ','))
      values.push_back(std::stod(item));
    if (static_cast<Eigen::Index>(values.size()) != size)
      throw std::runtime_error(
        std::string(flag) + " needs " + std::to_string(size) + " comma-separated values");
    return Eigen::Map<Eigen::VectorXd>(values.data(), size);
  }

  // Calls `call` once, prints its result `qdd`, then times it: R repeats of N calls, the
  // per-call time of each repeat, min and median over the repeats.
  template<typename Call>
  void measure(const char * route, Call call, const Eigen::VectorXd & qdd, const Options & options)
  {
    call();
    std::printf("qdd %s", route);
    for (Eigen::Index i = 0; i < qdd.size(); ++i)
      std::printf(" %.17g", qdd[i]);
    std::printf("\n");

    using clock = std::chrono::steady_clock;
    for (int i = 0; i < options.iterations; ++i) // warm caches and branch predictors
      call();
    std::vector<double> per_call;
    for (int r = 0; r < options.repeats; ++r)
    {
      const auto start = clock::now();
      for (int i = 0; i < options.iterations; ++i)
        call();
      const std::chrono::duration<double, std::nano> elapsed = clock::now() - start;
      per_call.push_back(elapsed.count() / options.iterations);
    }
    std::sort(per_call.begin(), per_call.end());
    std::printf("time %s %.1f %.1f\n", route, per_call.front(), per_call[per_call.size() / 2]);
  }
} // namespace

int main(int argc, char ** argv)
try
{
  const Options options = parse_options(argc, argv);
  pinocchio::Model model;
  model.loadFromText(options.model_path);
  const Eigen::VectorXd q = parse_vector(options.q, model.nq, "--q");
  const Eigen::VectorXd qd = parse_vector(options.qd, model.nv, "--qd");
  const Eigen::VectorXd tau = parse_vector(options.tau, model.nv, "--tau");

  // Everything is allocated here, once: no route allocates per call.
  pinocchio::Data data(model);
  Eigen::VectorXd qdd(model.nv);
  // crba fills only the upper triangle of data.M, which is the one an Upper LLT reads.
  Eigen::LLT<Eigen::MatrixXd, Eigen::Upper> llt(model.nv);

  // M(q) by CRBA, the bias n(q, q̇) by RNEA, q̈ = M⁻¹ (τ − n) by Eigen's dense Cholesky.
  measure(
    "pinocchio_crba_nle_llt",
    [&] {
      opaque(q.data());
      pinocchio::crba(model, data, q);
      pinocchio::nonLinearEffects(model, data, q, qd);
      qdd.noalias() = tau - data.nle;
      llt.compute(data.M);
      llt.solveInPlace(qdd);
      opaque(qdd.data());
    },
    qdd, options);
  // The same with Pinocchio's own Cholesky, which follows the kinematic tree's sparsity.
  measure(
    "pinocchio_crba_nle_cholesky",
    [&] {
      opaque(q.data());
      pinocchio::crba(model, data, q);
      pinocchio::nonLinearEffects(model, data, q, qd);
      pinocchio::cholesky::decompose(model, data);
      qdd.noalias() = tau - data.nle;
      pinocchio::cholesky::solve(model, data, qdd);
      opaque(qdd.data());
    },
    qdd, options);
  // The articulated-body algorithm, in both of Pinocchio's frame conventions.
  measure(
    "pinocchio_aba_local",
    [&] {
      opaque(q.data());
      pinocchio::aba(model, data, q, qd, tau, pinocchio::Convention::LOCAL);
      opaque(data.ddq.data());
    },
    data.ddq, options);
  measure(
    "pinocchio_aba_world",
    [&] {
      opaque(q.data());
      pinocchio::aba(model, data, q, qd, tau, pinocchio::Convention::WORLD);
      opaque(data.ddq.data());
    },
    data.ddq, options);
  return EXIT_SUCCESS;
}
catch (const std::exception & error)
{
  std::fprintf(stderr, "forward_dynamics: %s\n", error.what());
  return EXIT_FAILURE;
}
