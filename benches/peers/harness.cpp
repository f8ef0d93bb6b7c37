// benches/peers/harness.cpp: arcgen's generated law against CasADi's generated C and Pinocchio,
// timed side by side on one core. Built and run by benches/peers/run.sh (see README.md there).
//
//   harness --robot R [--data target/peers] [--cpu N] [--rounds 31] [--batches 5]
//           [--batch-us 400] [--json | --json-out FILE]
//
// Prints the per-round table, the medians and ranges; --json prints one JSON object instead,
// --json-out FILE writes it to FILE as well as printing the table.
//
// Contestants, all on the same 64 random law inputs (OUT/R/inputs.txt, arcgen_law's flat layout),
// cycled in order, each call writing its own output buffer:
//   arcgen        arcgen_law(R, input, output): the generated kernel through the C API (the name
//                 is looked up and the arrays checked on every call); tau and adot.
//   arcgen_x4     arcgen_law4(R, input4, output4): the batched kernel, four of the inputs per call
//                 in SIMD lanes (16 groups of 4, interleaved as arcgen_law4 wants them, prepared
//                 before timing); reported per state (ns per call / 4).
//   casadi_cse    CasADi's C of the same law, Function built with cse (R_law_cse); tau and adot.
//   casadi_nocse  the same graph without cse (R_law_nocse).
//   casadi_id     CasADi's C of RNEA with the nominal parameters folded in (R_id): tau only.
//   pin_rnea      pinocchio::rnea(model, data, q, qd, qdd_d): tau only, the model's parameters.
//   pin_reglaw    the regressor law with Pinocchio: qd_r, qdd_r, s as the law defines them, then
//                 Y = computeJointTorqueRegressor(model, data, q, qd, qdd_r),
//                 tau = Y a - Kd s, adot = -P .* (Y' s)   (a, P: the input's, in Pinocchio's
//                 parameter order). Y(q, qd, qdd_r) is the regressor of M qdd_r + C(q, qd) qd + g:
//                 Pinocchio has no Y(q, qd, qd_r, qdd_r), so this is the closest law it offers.
//
// Before timing, every contestant's output is checked (exit status 1 on a failure): CasADi's
// compiled law against arcgen_law to 1e-12 (norm-wise relative, tau and adot apart), CasADi's ID
// against arcgen_inverse_dynamics to 1e-12, the rebuilt Pinocchio model's RNEA against the
// Pinocchio wheel's (pin_rnea.txt) to 1e-12 and against arcgen_inverse_dynamics to 1e-9, Y a
// against RNEA to 1e-9, and the regressor law's tau against arcgen_law's on states where
// qd_r = qd (lambda = 0, q_d = q, qd_d = qd) with each side's nominal parameters, to 1e-9.
//
// Timing: the process is pinned to one CPU (sched_setaffinity). Each contestant is warmed up,
// then given a batch size (calls per batch, a multiple of 64) that lasts about --batch-us. In
// each of --rounds rounds every contestant runs --batches batches, in an order rotated per
// round, and its round time is the median batch's ns per call. Reported: per contestant the
// median of its round times and their range; per round the ratios, and their median and range.

#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include "arcgen.h"

#ifndef PEERS_CFLAGS
#define PEERS_CFLAGS "?"
#endif

typedef long long int casadi_int;
typedef int (*casadi_fn)(const double **arg, double **res, casadi_int *iw, double *w, int mem);
typedef int (*casadi_work_fn)(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);

// registry.h (written by run.sh) lists the robots whose CasADi C is linked in: PEER_ROBOT(name).
#define PEER_FN(R, F)                                                                           \
  extern "C" int R##_##F(const double **arg, double **res, casadi_int *iw, double *w, int mem); \
  extern "C" int R##_##F##_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);
#define PEER_ROBOT(R) PEER_FN(R, law_cse) PEER_FN(R, law_nocse) PEER_FN(R, id)
#include "registry.h"
#undef PEER_ROBOT

struct CasadiRobot {
  const char *name;
  casadi_fn law_cse, law_nocse, id;
  casadi_work_fn law_cse_work, law_nocse_work, id_work;
};
static const CasadiRobot CASADI_ROBOTS[] = {
#define PEER_ROBOT(R) {#R, R##_law_cse, R##_law_nocse, R##_id, R##_law_cse_work, R##_law_nocse_work, R##_id_work},
#include "registry.h"
#undef PEER_ROBOT
};

namespace {

[[noreturn]] void fail(const std::string &msg) {
  std::fprintf(stderr, "harness: %s\n", msg.c_str());
  std::exit(1);
}

std::vector<std::vector<double>> read_rows(const std::string &path) {
  std::ifstream f(path);
  if (!f) fail("cannot read " + path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream s(line);
    std::vector<double> row;
    double x;
    while (s >> x) row.push_back(x);
    if (!row.empty()) rows.push_back(row);
  }
  return rows;
}

double rel_err(const double *got, const double *want, size_t len) {
  double scale = 0, diff = 0;
  for (size_t i = 0; i < len; i++) {
    scale = std::max(scale, std::fabs(want[i]));
    diff = std::max(diff, std::fabs(got[i] - want[i]));
  }
  return scale > 0 ? diff / scale : diff;
}

// One CasADi function with its work arrays.
struct CasadiCall {
  casadi_fn f;
  std::vector<const double *> arg;
  std::vector<double *> res;
  std::vector<casadi_int> iw;
  std::vector<double> w;
  CasadiCall(casadi_fn fn, casadi_work_fn work) : f(fn) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    arg.assign(std::max<casadi_int>(sz_arg, 3), nullptr);
    res.assign(std::max<casadi_int>(sz_res, 2), nullptr);
    iw.assign(std::max<casadi_int>(sz_iw, 1), 0);
    w.assign(std::max<casadi_int>(sz_w, 1), 0.0);
  }
  inline void operator()() { f(arg.data(), res.data(), iw.data(), w.data(), 0); }
};

// Pinocchio's model, rebuilt from pin_model.txt.
pinocchio::Model load_pin_model(const std::string &path, size_t n) {
  std::ifstream f(path);
  if (!f) fail("cannot read " + path);
  std::string word;
  size_t count;
  f >> word >> count;
  if (word != "pinocchio-model" || count != n) fail(path + ": not a pinocchio-model of " + std::to_string(n) + " joints");
  pinocchio::Model model;
  f >> word >> model.gravity.linear()[0] >> model.gravity.linear()[1] >> model.gravity.linear()[2];
  model.gravity.angular().setZero();
  for (size_t k = 0; k < n; k++) {
    std::string kind, name;
    double parent, axis[3], r[9], p[3], mass, c[3], in[6];
    f >> word >> kind >> name >> parent;
    for (double &x : axis) f >> x;
    for (double &x : r) f >> x;
    for (double &x : p) f >> x;
    f >> mass;
    for (double &x : c) f >> x;
    for (double &x : in) f >> x;
    if (!f || word != "joint") fail(path + ": bad joint line " + std::to_string(k + 1));
    Eigen::Matrix3d rot;
    rot << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    pinocchio::SE3 placement(rot, Eigen::Vector3d(p[0], p[1], p[2]));
    Eigen::Vector3d ax(axis[0], axis[1], axis[2]);
    pinocchio::JointIndex id;
    auto add = [&](const auto &joint) {
      return model.addJoint(static_cast<pinocchio::JointIndex>(parent), joint, placement, name);
    };
    if (kind == "RX") id = add(pinocchio::JointModelRX());
    else if (kind == "RY") id = add(pinocchio::JointModelRY());
    else if (kind == "RZ") id = add(pinocchio::JointModelRZ());
    else if (kind == "PX") id = add(pinocchio::JointModelPX());
    else if (kind == "PY") id = add(pinocchio::JointModelPY());
    else if (kind == "PZ") id = add(pinocchio::JointModelPZ());
    else if (kind == "RU") id = add(pinocchio::JointModelRevoluteUnaligned(ax));
    else if (kind == "PU") id = add(pinocchio::JointModelPrismaticUnaligned(ax));
    else fail(path + ": unknown joint type " + kind);
    Eigen::Matrix3d inertia;
    inertia << in[0], in[1], in[3], in[1], in[2], in[4], in[3], in[4], in[5];
    model.appendBodyToJoint(id, pinocchio::Inertia(mass, Eigen::Vector3d(c[0], c[1], c[2]), inertia));
  }
  return model;
}

// Pinocchio's dynamic parameter i is arcgen's parameter PIN_FROM_ARCGEN[i] (pin_model.py).
const int PIN_FROM_ARCGEN[10] = {9, 6, 7, 8, 0, 3, 1, 4, 5, 2};

struct Stats {
  double median, min, max;
};

Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  size_t m = v.size();
  double med = m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
  return {med, v.front(), v.back()};
}

std::string loadavg() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "?";
}

volatile double sink;

}  // namespace

int main(int argc, char **argv) {
  std::string robot, data_dir = "target/peers";
  int cpu = -1, rounds = 31, batches = 5;
  double batch_us = 400;
  bool json = false;
  std::string json_out;
  for (int i = 1; i < argc; i++) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) fail(a + " needs a value");
      return argv[++i];
    };
    if (a == "--robot") robot = next();
    else if (a == "--data") data_dir = next();
    else if (a == "--cpu") cpu = std::stoi(next());
    else if (a == "--rounds") rounds = std::stoi(next());
    else if (a == "--batches") batches = std::stoi(next());
    else if (a == "--batch-us") batch_us = std::stod(next());
    else if (a == "--json") json = true;
    else if (a == "--json-out") json_out = next();
    else fail("unknown argument " + a + " (see the top of harness.cpp)");
  }
  const CasadiRobot *cr = nullptr;
  for (const auto &r : CASADI_ROBOTS)
    if (robot == r.name) cr = &r;
  if (!cr) fail("--robot: no CasADi code linked for `" + robot + "`");
  size_t n;
  if (arcgen_robot_dof(robot.c_str(), &n) != ARCGEN_OK) fail(arcgen_last_error());

  // Pin to one CPU: the last one this process may use, unless --cpu says.
  cpu_set_t set;
  CPU_ZERO(&set);
  sched_getaffinity(0, sizeof set, &set);
  if (cpu < 0)
    for (int c = 0; c < CPU_SETSIZE; c++)
      if (CPU_ISSET(c, &set)) cpu = c;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0) fail("sched_setaffinity to CPU " + std::to_string(cpu) + " failed");

  const std::string dir = data_dir + "/" + robot + "/";
  auto inputs = read_rows(dir + "inputs.txt");
  const size_t N_IN = 27 * n, N_OUT = 11 * n, COUNT = inputs.size();
  if (COUNT != 64) fail(dir + "inputs.txt: expected 64 inputs");
  for (auto &row : inputs)
    if (row.size() != N_IN) fail(dir + "inputs.txt: a row is not 27n long");
  // Contiguous, 64-byte aligned input and output arrays.
  double *in = static_cast<double *>(std::aligned_alloc(64, ((COUNT * N_IN * 8 + 63) / 64) * 64));
  double *out = static_cast<double *>(std::aligned_alloc(64, ((COUNT * N_OUT * 8 + 63) / 64) * 64));
  for (size_t i = 0; i < COUNT; i++) std::copy(inputs[i].begin(), inputs[i].end(), in + i * N_IN);
  std::fill(out, out + COUNT * N_OUT, 0.0);
  auto X = [&](size_t i) { return in + i * N_IN; };
  auto Y_ = [&](size_t i) { return out + i * N_OUT; };
  // The same inputs as 16 groups of four states for arcgen_law4: entry e of state j of group g at
  // in4[g·4·N_IN + 4e + j].
  const size_t GROUPS = COUNT / 4;
  double *in4 = static_cast<double *>(std::aligned_alloc(64, ((COUNT * N_IN * 8 + 63) / 64) * 64));
  double *out4 = static_cast<double *>(std::aligned_alloc(64, ((COUNT * N_OUT * 8 + 63) / 64) * 64));
  for (size_t g = 0; g < GROUPS; g++)
    for (size_t j = 0; j < 4; j++)
      for (size_t e = 0; e < N_IN; e++) in4[g * 4 * N_IN + 4 * e + j] = X(4 * g + j)[e];
  std::fill(out4, out4 + COUNT * N_OUT, 0.0);

  // ---------------------------------------------------------------- the contestants
  CasadiCall cse(cr->law_cse, cr->law_cse_work), nocse(cr->law_nocse, cr->law_nocse_work), cid(cr->id, cr->id_work);
  auto run_arcgen = [&](size_t i) {
    if (arcgen_law(robot.c_str(), X(i), Y_(i)) != ARCGEN_OK) fail(arcgen_last_error());
  };
  auto run_arcgen4 = [&](size_t g) {
    if (arcgen_law4(robot.c_str(), in4 + g * 4 * N_IN, out4 + g * 4 * N_OUT) != ARCGEN_OK) fail(arcgen_last_error());
  };
  auto run_law = [&](CasadiCall &c, size_t i) {
    c.arg[0] = X(i);
    c.res[0] = Y_(i);
    c.res[1] = Y_(i) + n;
    c();
  };
  auto run_cid = [&](size_t i) {
    cid.arg[0] = X(i);
    cid.arg[1] = X(i) + n;
    cid.arg[2] = X(i) + 4 * n;
    cid.res[0] = Y_(i);
    cid();
  };

  pinocchio::Model model = load_pin_model(dir + "pin_model.txt", n);
  pinocchio::Data data(model);
  using Vec = Eigen::VectorXd;
  using CMap = Eigen::Map<const Vec>;
  using MMap = Eigen::Map<Vec>;
  // a and P of every input in Pinocchio's parameter order (the harness's setup, not timed).
  std::vector<Vec> a_pin(COUNT, Vec(10 * n)), p_pin(COUNT, Vec(10 * n));
  for (size_t i = 0; i < COUNT; i++)
    for (size_t k = 0; k < n; k++)
      for (int j = 0; j < 10; j++) {
        p_pin[i][10 * k + j] = X(i)[7 * n + 10 * k + PIN_FROM_ARCGEN[j]];
        a_pin[i][10 * k + j] = X(i)[17 * n + 10 * k + PIN_FROM_ARCGEN[j]];
      }
  auto run_rnea = [&](size_t i) {
    const double *x = X(i);
    pinocchio::rnea(model, data, CMap(x, n), CMap(x + n, n), CMap(x + 4 * n, n));
  };
  Vec qd_r(n), qdd_r(n), s(n), yts(10 * n);
  auto run_reglaw = [&](const double *x, double *y, const Vec &a, const Vec &p) {
    CMap q(x, n), qd(x + n, n), q_d(x + 2 * n, n), qd_d(x + 3 * n, n), qdd_d(x + 4 * n, n), lam(x + 5 * n, n),
        kd(x + 6 * n, n);
    qd_r.noalias() = qd_d - lam.cwiseProduct(q - q_d);
    qdd_r.noalias() = qdd_d - lam.cwiseProduct(qd - qd_d);
    s.noalias() = qd - qd_r;
    const auto &Y = pinocchio::computeJointTorqueRegressor(model, data, q, qd, qdd_r);
    MMap tau(y, n), adot(y + n, 10 * n);
    tau.noalias() = Y * a;
    tau -= kd.cwiseProduct(s);
    yts.noalias() = Y.transpose() * s;
    adot = -p.cwiseProduct(yts);
  };

  // ---------------------------------------------------------------- checks, before any timing
  std::map<std::string, double> worst;
  std::vector<double> ref(N_OUT), tmp(N_OUT);
  auto note = [&](const std::string &key, double e, double tol) {
    worst[key] = std::max(worst[key], e);
    if (!(e <= tol)) fail(robot + ": check `" + key + "` failed: relative error " + std::to_string(e));
  };
  auto pin_rnea_ref = read_rows(dir + "pin_rnea.txt");
  if (pin_rnea_ref.size() != COUNT) fail(dir + "pin_rnea.txt: expected 64 rows");
  Vec params_nominal(10 * n);
  for (size_t k = 0; k < n; k++) params_nominal.segment<10>(10 * k) = model.inertias[k + 1].toDynamicParameters();
  std::vector<double> a_arcgen(10 * n);
  if (arcgen_robot_params(robot.c_str(), a_arcgen.data()) != ARCGEN_OK) fail(arcgen_last_error());
  for (size_t i = 0; i < COUNT; i++) {
    const double *x = X(i);
    if (arcgen_law(robot.c_str(), x, ref.data()) != ARCGEN_OK) fail(arcgen_last_error());
    for (auto *c : {&cse, &nocse}) {
      run_law(*c, i);
      const std::string key = c == &cse ? "casadi_cse" : "casadi_nocse";
      note(key + " tau", rel_err(Y_(i), ref.data(), n), 1e-12);
      note(key + " adot", rel_err(Y_(i) + n, ref.data() + n, 10 * n), 1e-12);
    }
    if (i % 4 == 0) {
      run_arcgen4(i / 4);
      for (size_t j = 0; j < 4; j++) {
        if (arcgen_law(robot.c_str(), X(i + j), tmp.data()) != ARCGEN_OK) fail(arcgen_last_error());
        std::vector<double> lane(N_OUT);
        for (size_t e = 0; e < N_OUT; e++) lane[e] = out4[(i / 4) * 4 * N_OUT + 4 * e + j];
        note("arcgen_x4 tau vs arcgen_law", rel_err(lane.data(), tmp.data(), n), 1e-14);
        note("arcgen_x4 adot vs arcgen_law", rel_err(lane.data() + n, tmp.data() + n, 10 * n), 1e-14);
      }
    }
    std::vector<double> id(n);
    if (arcgen_inverse_dynamics(robot.c_str(), x, x + n, x + 4 * n, id.data()) != ARCGEN_OK) fail(arcgen_last_error());
    run_cid(i);
    note("casadi_id tau vs arcgen ID", rel_err(Y_(i), id.data(), n), 1e-12);
    run_rnea(i);
    note("pin_rnea vs Pinocchio wheel", rel_err(data.tau.data(), pin_rnea_ref[i].data(), n), 1e-12);
    note("pin_rnea vs arcgen ID", rel_err(data.tau.data(), id.data(), n), 1e-9);
    Vec tau_rnea = data.tau;
    const auto &Yr = pinocchio::computeJointTorqueRegressor(model, data, CMap(x, n), CMap(x + n, n), CMap(x + 4 * n, n));
    Vec ya = Yr * params_nominal;
    note("pin Y a vs RNEA", rel_err(ya.data(), tau_rnea.data(), n), 1e-9);
    // The two laws agree where qd_r = qd: lambda = 0, q_d = q, qd_d = qd; each side's nominal parameters.
    std::vector<double> xs(x, x + N_IN);
    for (size_t k = 0; k < n; k++) {
      xs[2 * n + k] = x[k];
      xs[3 * n + k] = x[n + k];
      xs[5 * n + k] = 0.0;
    }
    std::copy(a_arcgen.begin(), a_arcgen.end(), xs.begin() + 17 * n);
    if (arcgen_law(robot.c_str(), xs.data(), ref.data()) != ARCGEN_OK) fail(arcgen_last_error());
    run_reglaw(xs.data(), tmp.data(), params_nominal, p_pin[i]);
    note("pin_reglaw tau vs arcgen law (qd_r = qd)", rel_err(tmp.data(), ref.data(), n), 1e-9);
  }

  // ---------------------------------------------------------------- timing
  struct Contestant {
    std::string name;
    std::function<double(size_t)> batch;  // ns per call over `calls` calls
    size_t calls = 64;
    std::vector<double> rounds;
  };
  using clk = std::chrono::steady_clock;
  auto timed = [&](auto body) {
    return [body](size_t calls) mutable {
      auto t0 = clk::now();
      for (size_t c = 0; c < calls; c++) body(c & 63);
      auto t1 = clk::now();
      return std::chrono::duration<double, std::nano>(t1 - t0).count() / double(calls);
    };
  };
  std::vector<Contestant> cs;
  cs.push_back({"arcgen", timed(run_arcgen)});
  cs.push_back({"arcgen_x4", [per_call = timed([&](size_t i) { run_arcgen4(i % GROUPS); })](size_t calls) mutable {
                  return per_call(calls) / 4.0;  // ns per state
                }});
  cs.push_back({"casadi_cse", timed([&](size_t i) { run_law(cse, i); })});
  cs.push_back({"casadi_nocse", timed([&](size_t i) { run_law(nocse, i); })});
  cs.push_back({"casadi_id", timed(run_cid)});
  cs.push_back({"pin_rnea", timed(run_rnea)});
  cs.push_back({"pin_reglaw", timed([&](size_t i) { run_reglaw(X(i), Y_(i), a_pin[i], p_pin[i]); })});

  const std::string load_before = loadavg();
  for (auto &c : cs) {
    auto t0 = clk::now();
    double ns = 0;
    while (std::chrono::duration<double, std::milli>(clk::now() - t0).count() < 100) ns = c.batch(64);
    for (int k = 0; k < 3; k++) ns = std::min(ns, c.batch(64));
    c.calls = std::max<size_t>(64, size_t(batch_us * 1000.0 / ns / 64.0 + 0.5) * 64);
  }
  for (int r = 0; r < rounds; r++) {
    for (size_t j = 0; j < cs.size(); j++) {
      auto &c = cs[(j + r) % cs.size()];
      std::vector<double> b;
      for (int k = 0; k < batches; k++) b.push_back(c.batch(c.calls));
      c.rounds.push_back(stats(b).median);
      sink = Y_(0)[0] + data.tau[0];
    }
  }
  const std::string load_after = loadavg();

  std::map<std::string, const Contestant *> by;
  for (auto &c : cs) by[c.name] = &c;
  struct Ratio {
    std::string name, what;
    const char *num, *den;
    std::string target;
  };
  const std::vector<Ratio> ratios = {
      {"arcgen/casadi_cse", "arcgen time / CasADi-cse time, full law", "arcgen", "casadi_cse", "<= 0.5"},
      {"arcgen/casadi_nocse", "arcgen time / CasADi no-cse time, full law", "arcgen", "casadi_nocse", ""},
      {"pin_rnea/arcgen", "Pinocchio RNEA time / arcgen law time", "pin_rnea", "arcgen", ">= 4"},
      {"pin_reglaw/arcgen", "Pinocchio regressor law time / arcgen law time", "pin_reglaw", "arcgen", ">= 10"},
      {"casadi_id/arcgen", "CasADi ID time / arcgen law time", "casadi_id", "arcgen", ""},
      {"arcgen_x4/casadi_cse", "arcgen batched time per state / CasADi-cse time, full law", "arcgen_x4", "casadi_cse", ""},
  };
  std::vector<std::vector<double>> ratio_rounds;
  for (auto &q : ratios) {
    std::vector<double> v;
    for (int r = 0; r < rounds; r++) v.push_back(by[q.num]->rounds[r] / by[q.den]->rounds[r]);
    ratio_rounds.push_back(v);
  }

  auto write_json = [&](FILE *o) {
    std::fprintf(o, "{\"robot\":\"%s\",\"dof\":%zu,\"cpu\":%d,\"cpu_model\":\"%s\",\"compiler\":\"%s\",\"cflags\":\"%s\",",
                robot.c_str(), n, cpu, cpu_model().c_str(), __VERSION__, PEERS_CFLAGS);
    std::fprintf(o, "\"arcgen\":\"%s\",\"pinocchio\":\"%s\",\"eigen\":\"%d.%d.%d\",", arcgen_version(), PINOCCHIO_VERSION,
                EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION);
    std::fprintf(o, "\"rounds\":%d,\"batches\":%d,\"batch_us\":%g,\"load_before\":\"%s\",\"load_after\":\"%s\",", rounds,
                batches, batch_us, load_before.c_str(), load_after.c_str());
    std::fprintf(o, "\"checks\":{");
    bool first = true;
    for (auto &w : worst) std::fprintf(o, "%s\"%s\":%.3e", first ? "" : ",", w.first.c_str(), w.second), first = false;
    std::fprintf(o, "},\"ns\":{");
    for (size_t j = 0; j < cs.size(); j++) {
      Stats st = stats(cs[j].rounds);
      std::fprintf(o, "%s\"%s\":{\"median\":%.2f,\"min\":%.2f,\"max\":%.2f,\"calls_per_batch\":%zu,\"rounds\":[", j ? "," : "",
                  cs[j].name.c_str(), st.median, st.min, st.max, cs[j].calls);
      for (int r = 0; r < rounds; r++) std::fprintf(o, "%s%.2f", r ? "," : "", cs[j].rounds[r]);
      std::fprintf(o, "]}");
    }
    std::fprintf(o, "},\"ratios\":{");
    for (size_t q = 0; q < ratios.size(); q++) {
      Stats st = stats(ratio_rounds[q]);
      std::fprintf(o, "%s\"%s\":{\"median\":%.4f,\"min\":%.4f,\"max\":%.4f,\"target\":\"%s\",\"rounds\":[", q ? "," : "",
                  ratios[q].name.c_str(), st.median, st.min, st.max, ratios[q].target.c_str());
      for (int r = 0; r < rounds; r++) std::fprintf(o, "%s%.4f", r ? "," : "", ratio_rounds[q][r]);
      std::fprintf(o, "]}");
    }
    std::fprintf(o, "}}\n");
  };
  if (!json_out.empty()) {
    FILE *o = std::fopen(json_out.c_str(), "w");
    if (!o) fail("cannot write " + json_out);
    write_json(o);
    std::fclose(o);
  }
  if (json) {
    write_json(stdout);
    return 0;
  }

  std::printf("%s (%zu joints) on CPU %d (%s), %d rounds x %d batches of ~%g us; load %s -> %s\n", robot.c_str(), n, cpu,
              cpu_model().c_str(), rounds, batches, batch_us, load_before.c_str(), load_after.c_str());
  std::printf("checks passed (largest relative errors):");
  for (auto &w : worst) std::printf(" %s %.1e;", w.first.c_str(), w.second);
  std::printf("\nper round (ns per call):\n  round");
  for (auto &c : cs) std::printf(" %13s", c.name.c_str());
  for (auto &q : ratios) std::printf(" %19s", q.name.c_str());
  std::printf("\n");
  for (int r = 0; r < rounds; r++) {
    std::printf("  %5d", r + 1);
    for (auto &c : cs) std::printf(" %13.1f", c.rounds[r]);
    for (size_t q = 0; q < ratios.size(); q++) std::printf(" %19.3f", ratio_rounds[q][r]);
    std::printf("\n");
  }
  std::printf("ns per call, median of rounds [range]:\n");
  for (auto &c : cs) {
    Stats st = stats(c.rounds);
    std::printf("  %-13s %9.1f  [%.1f, %.1f]\n", c.name.c_str(), st.median, st.min, st.max);
  }
  std::printf("ratios, median of rounds [range]:\n");
  for (size_t q = 0; q < ratios.size(); q++) {
    Stats st = stats(ratio_rounds[q]);
    std::printf("  %-20s %7.3f  [%.3f, %.3f]%s%s   (%s)\n", ratios[q].name.c_str(), st.median, st.min, st.max,
                ratios[q].target.empty() ? "" : "  target ", ratios[q].target.c_str(), ratios[q].what.c_str());
  }
  return 0;
}
