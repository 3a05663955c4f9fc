// C interface over Ceres 2.1 for bounded nonlinear least squares
// (ident/include/dynacc/ident/lsq.h, docs/solvers.md).
//
// Every residual is its own Ceres residual block of size 1, so that a robust
// loss acts on each residual (Ceres applies a loss to a block's squared
// norm). The blocks read one shared cache that calls the user's callback
// once per point, so the block split costs no extra user evaluations.

#include "dynacc/util/err.h"
#include "dynacc/ident/lsq.h"

#include <ceres/ceres.h>
#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace {

// glog prints warnings to stderr and, once initialised, writes log files;
// InitGoogleLogging twice aborts (docs/solvers.md, known traps). Raise the threshold so
// that nothing below FATAL is logged anywhere, once, thread-safely.
void silence_glog() {
  static std::once_flag once;
  std::call_once(once, [] {
    FLAGS_logtostderr = false;
    FLAGS_alsologtostderr = false;
    FLAGS_stderrthreshold = google::GLOG_FATAL;
    FLAGS_minloglevel = google::GLOG_FATAL;
    if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging("dynacc");
  });
}

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

// One residual and Jacobian per point, shared by the m size-1 blocks. Ceres
// evaluates all blocks at one point before moving on, so a cache of the last
// point serves them all; the mutex makes threads > 1 safe.
struct point_cache {
  std::mutex mu;
  std::vector<double> x, r, J;
  bool have_r = false, have_J = false, failed = false;
  long residual_evals = 0, jacobian_evals = 0, residual_calls = 0;
};

struct ident_lsq {
  int n = 0, m = 0;
  ident_residual_fn res = nullptr;
  ident_jacobian_fn jac = nullptr;
  void *user = nullptr;
  std::vector<double> lo, hi;
  std::vector<int> held;
  std::vector<int> bound_state;
  bool solved = false;
  double fd_rel_step = IDENT_LSQ_FD_REL_STEP_DEFAULT;
  int loss = IDENT_LOSS_NONE;
  double loss_scale = 1.0;
  std::vector<double> fd_work;
  point_cache cache;
  std::vector<std::unique_ptr<ceres::CostFunction>> rows;
};

namespace {

int counted_residual(void *self, const double *x, double *r) {
  ident_lsq *p = static_cast<ident_lsq *>(self);
  p->cache.residual_calls++;
  return p->res(p->user, x, r);
}

// Fills the cache at x (residual, and the Jacobian when asked); false when a
// callback fails there. Called with the cache mutex held.
bool cache_fill(ident_lsq *p, const double *x, bool need_jac) {
  point_cache &c = p->cache;
  const size_t nb = sizeof(double) * static_cast<size_t>(p->n);
  if (!c.have_r || std::memcmp(c.x.data(), x, nb) != 0) {
    std::memcpy(c.x.data(), x, nb);
    c.have_J = false;
    c.residual_evals++;
    c.failed = counted_residual(p, x, c.r.data()) != 0;
    c.have_r = true;
  }
  if (c.failed) return false;
  if (need_jac && !c.have_J) {
    c.jacobian_evals++;
    int rc;
    if (p->jac) {
      rc = p->jac(p->user, x, c.J.data());
    } else {
      rc = ident_fd_jacobian(counted_residual, p, p->n, p->m, x, p->lo.data(), p->hi.data(),
                             p->fd_rel_step, 0, p->n, c.J.data(), p->fd_work.data(), nullptr);
    }
    if (rc != 0) return false;
    c.have_J = true;
  }
  return true;
}

class residual_row final : public ceres::CostFunction {
 public:
  residual_row(ident_lsq *p, int i) : p_(p), i_(i) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(p->n);
  }
  bool Evaluate(double const *const *params, double *residuals, double **jacobians) const override {
    const bool need_jac = jacobians != nullptr && jacobians[0] != nullptr;
    std::lock_guard<std::mutex> lock(p_->cache.mu);
    if (!cache_fill(p_, params[0], need_jac)) return false;
    residuals[0] = p_->cache.r[i_];
    if (need_jac) {
      const double *row = p_->cache.J.data() + static_cast<size_t>(i_) * p_->n;
      std::memcpy(jacobians[0], row, sizeof(double) * static_cast<size_t>(p_->n));
    }
    return std::isfinite(residuals[0]);
  }

 private:
  ident_lsq *p_;
  int i_;
};

std::unique_ptr<ceres::LossFunction> make_loss(int loss, double scale) {
  switch (loss) {
    case IDENT_LOSS_HUBER: return std::make_unique<ceres::HuberLoss>(scale);
    case IDENT_LOSS_CAUCHY: return std::make_unique<ceres::CauchyLoss>(scale);
    default: return nullptr;
  }
}

ceres::Problem::Options problem_options() {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  return po;
}

void add_rows(ident_lsq *p, ceres::Problem &pb, double *x, ceres::LossFunction *loss) {
  for (int i = 0; i < p->m; i++) pb.AddResidualBlock(p->rows[i].get(), loss, x);
}

int check_options(const ident_lsq_opts *o, dyn_err *err) {
  if (o->method != IDENT_LSQ_LM && o->method != IDENT_LSQ_DOGLEG)
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq: method %d is not IDENT_LSQ_LM (0) or IDENT_LSQ_DOGLEG (1)",
                       o->method);
  if (o->loss < IDENT_LOSS_NONE || o->loss > IDENT_LOSS_CAUCHY)
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq: loss %d is not NONE (0), HUBER (1) or CAUCHY (2)", o->loss);
  if (!(o->loss_scale > 0 && std::isfinite(o->loss_scale)))
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq: loss_scale %g must be finite and > 0", o->loss_scale);
  if (o->max_iterations < 1)
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq: max_iterations %d must be >= 1", o->max_iterations);
  if (!(o->function_tolerance > 0) || !(o->gradient_tolerance > 0) || !(o->parameter_tolerance > 0))
    return dyn_err_set(err, DYN_EINVAL,
                       "ident_lsq: tolerances must be > 0 (function %g, gradient %g, parameter %g)",
                       o->function_tolerance, o->gradient_tolerance, o->parameter_tolerance);
  if (o->threads < 1) return dyn_err_set(err, DYN_EINVAL, "ident_lsq: threads %d must be >= 1", o->threads);
  if (!(o->fd_rel_step > 0 && o->fd_rel_step <= 0.1))
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq: fd_rel_step %g is out of range (allowed (0, 0.1])",
                       o->fd_rel_step);
  if (!(o->cost_change_stop >= 0 && std::isfinite(o->cost_change_stop)))
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq: cost_change_stop %g must be finite and >= 0 (0: off)",
                       o->cost_change_stop);
  if (!(o->max_time_s >= 0 && std::isfinite(o->max_time_s)))
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq: max_time_s %g must be finite and >= 0 (0: no limit)", o->max_time_s);
  if (!(o->bound_tol >= 0 && o->bound_tol < 1))
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq: bound_tol %g is out of range (allowed [0, 1))", o->bound_tol);
  return DYN_OK;
}

int termination_of(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE:
    case ceres::USER_SUCCESS: return IDENT_LSQ_CONVERGENCE;
    case ceres::NO_CONVERGENCE: return IDENT_LSQ_MAX_ITERATIONS;
    default: return IDENT_LSQ_FAILURE;
  }
}

struct solve_result {
  int termination = IDENT_LSQ_NOT_RUN;
  std::string status = "NOT_RUN"; // Ceres' TerminationType name
  std::string message;
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  bool handed_over = false; // stopped early: the same bounds active twice, for the bound re-solve
};

// The caller's per-iteration callback, the cost-change stop and the early
// hand-over to the bound re-solve.
class iteration_hook : public ceres::IterationCallback {
 public:
  iteration_hook(const ident_lsq *p, const ident_lsq_opts *o, const double *x, const std::vector<int> &held,
                 bool hand_over)
      : p_(p), o_(o), x_(x), held_(held), hand_over_(hand_over) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary &s) override {
    if (o_->on_iteration) o_->on_iteration(o_->on_iteration_user, s.iteration, s.cost, s.cumulative_time_in_seconds);
    if (o_->cost_change_stop > 0 && s.iteration > 0 && s.step_is_successful && s.cost_change < o_->cost_change_stop) {
      small_change = s.cost_change;
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    if (hand_over_ && s.step_is_successful) {
      std::vector<int> now = on_bound();
      bool again = !now.empty() && now == last_;
      last_ = now;
      if (again) {
        handed_over = true;
        return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
      }
    }
    return ceres::SOLVER_CONTINUE;
  }
  bool handed_over = false;
  double small_change = -1; // >= 0: stopped by cost_change_stop after a step of this change

 private:
  // The free parameters on a bound at the current x (updated every iteration).
  std::vector<int> on_bound() const;
  const ident_lsq *p_;
  const ident_lsq_opts *o_;
  const double *x_;
  const std::vector<int> &held_;
  bool hand_over_;
  std::vector<int> last_;
};

// One Ceres solve of x in place, with the parameters listed in held_idx
// kept constant (a SubsetManifold, or the whole block when all are held).
bool on_lower(double x, double lo, double tol);
bool on_upper(double x, double hi, double tol);

std::vector<int> iteration_hook::on_bound() const {
  std::vector<int> b;
  for (int j = 0; j < p_->n; j++)
    if (std::find(held_.begin(), held_.end(), j) == held_.end() &&
        (on_lower(x_[j], p_->lo[j], o_->bound_tol) || on_upper(x_[j], p_->hi[j], o_->bound_tol)))
      b.push_back(j);
  return b;
}

// hand_over: stop when the same free parameters sit on a bound after two
// successful steps in a row (projected steps against an active bound creep);
// the caller then re-solves with them held.
solve_result run_solve(ident_lsq *p, const ident_lsq_opts *o, double *x, const std::vector<int> &held_idx,
                       double max_time_s, bool hand_over = false) {
  std::unique_ptr<ceres::LossFunction> loss = make_loss(o->loss, o->loss_scale);
  std::unique_ptr<ceres::Manifold> manifold;
  ceres::Problem pb(problem_options());
  add_rows(p, pb, x, loss.get());
  for (int j = 0; j < p->n; j++) {
    if (std::isfinite(p->lo[j])) pb.SetParameterLowerBound(x, j, p->lo[j]);
    if (std::isfinite(p->hi[j])) pb.SetParameterUpperBound(x, j, p->hi[j]);
  }
  if (!held_idx.empty()) {
    manifold = std::make_unique<ceres::SubsetManifold>(p->n, held_idx);
    pb.SetManifold(x, manifold.get());
  }
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type =
      o->method == IDENT_LSQ_DOGLEG ? ceres::DOGLEG : ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  // With bounds, Ceres follows an infeasible trust-region step by a line
  // search along the projected step whose every trial evaluates the
  // Jacobian (n residual vectors by differences): 9 Jacobians at the end of
  // one identification solve, for cost changes far below its statistics.
  // 0 turns it off: the projected step is accepted or rejected by the
  // trust-region ratio like any other (docs/solvers.md, known traps).
  so.max_num_line_search_step_size_iterations = 0;
  so.max_num_iterations = o->max_iterations;
  so.function_tolerance = o->function_tolerance;
  so.gradient_tolerance = o->gradient_tolerance;
  so.parameter_tolerance = o->parameter_tolerance;
  so.num_threads = o->threads;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  if (max_time_s > 0) so.max_solver_time_in_seconds = max_time_s;
  iteration_hook hook(p, o, x, held_idx, hand_over);
  if (o->on_iteration || o->cost_change_stop > 0 || hand_over) so.callbacks.push_back(&hook);
  so.update_state_every_iteration = hand_over;
  ceres::Solver::Summary sum;
  ceres::Solve(so, &pb, &sum);
  solve_result r;
  r.termination = termination_of(sum.termination_type);
  // Ceres ends both limits with NO_CONVERGENCE; its message says which ("Maximum solver time reached").
  if (r.termination == IDENT_LSQ_MAX_ITERATIONS && max_time_s > 0 && sum.message.find("solver time") != std::string::npos)
    r.termination = IDENT_LSQ_TIME_LIMIT;
  r.handed_over = hook.handed_over;
  r.status = ceres::TerminationTypeToString(sum.termination_type);
  r.message = sum.message;
  char text[160];
  if (hook.small_change >= 0) {
    std::snprintf(text, sizeof text, "Cost change %.3g < %.3g after a successful step.", hook.small_change,
                  o->cost_change_stop);
    r.message = text;
  } else if (hook.handed_over) {
    r.message = "The same bounds active after two successful steps: handed over to the bound re-solve.";
  }
  r.iterations = sum.num_successful_steps + sum.num_unsuccessful_steps;
  r.initial_cost = sum.initial_cost;
  r.final_cost = sum.final_cost;
  return r;
}

// Cost and gradient at x without bounds or held parameters (loss applied).
bool evaluate_at(ident_lsq *p, double *x, int loss_kind, double loss_scale, double *cost,
                 std::vector<double> *grad, ceres::CRSMatrix *jac) {
  std::unique_ptr<ceres::LossFunction> loss = make_loss(loss_kind, loss_scale);
  ceres::Problem pb(problem_options());
  add_rows(p, pb, x, loss.get());
  ceres::Problem::EvaluateOptions eo;
  return pb.Evaluate(eo, cost, nullptr, grad, jac);
}

bool on_lower(double x, double lo, double tol) {
  return std::isfinite(lo) && x <= lo + tol * std::max(1.0, std::fabs(lo));
}
bool on_upper(double x, double hi, double tol) {
  return std::isfinite(hi) && x >= hi - tol * std::max(1.0, std::fabs(hi));
}

std::vector<int> held_indices(const ident_lsq *p) {
  std::vector<int> idx;
  for (int j = 0; j < p->n; j++)
    if (p->held[j]) idx.push_back(j);
  return idx;
}

void fill_bound_state(ident_lsq *p, const double *x, double tol) {
  for (int j = 0; j < p->n; j++) {
    int s = 0;
    if (!p->held[j]) {
      if (on_lower(x[j], p->lo[j], tol)) s = -1;
      else if (on_upper(x[j], p->hi[j], tol)) s = 1;
    }
    p->bound_state[j] = s;
  }
}

// Counts on-bound parameters whose gradient would lower F by moving into
// the box: at a lower bound dF/dx_j < 0, at an upper bound > 0.
int count_kkt_wrong(ident_lsq *p, double *x, const ident_lsq_opts *o) {
  double cost;
  std::vector<double> g;
  if (!evaluate_at(p, x, o->loss, o->loss_scale, &cost, &g, nullptr)) return 0;
  double gmax = 0;
  for (double v : g) gmax = std::max(gmax, std::fabs(v));
  const double tol = std::max(o->gradient_tolerance, 1e-8 * gmax);
  int wrong = 0;
  for (int j = 0; j < p->n; j++) {
    if (p->bound_state[j] < 0 && g[j] < -tol) wrong++;
    if (p->bound_state[j] > 0 && g[j] > tol) wrong++;
  }
  return wrong;
}

void copy_message(char *dst, size_t cap, const std::string &s) {
  std::snprintf(dst, cap, "%s", s.c_str());
}

int check_start(const ident_lsq *p, const double *x, dyn_err *err) {
  for (int j = 0; j < p->n; j++) {
    if (!std::isfinite(x[j]))
      return dyn_err_set(err, DYN_EINVAL, "ident_lsq_solve: start x[%d] = %g is not finite", j, x[j]);
    if (x[j] < p->lo[j] || x[j] > p->hi[j])
      return dyn_err_set(err, DYN_ERANGE, "ident_lsq_solve: start x[%d] = %.17g is outside its bounds [%g, %g]", j,
                         x[j], p->lo[j], p->hi[j]);
  }
  return DYN_OK;
}

void reset_counters(point_cache &c) {
  c.residual_evals = c.jacobian_evals = c.residual_calls = 0;
  c.have_r = c.have_J = c.failed = false;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The solve proper: first solve, then (docs/solvers.md, known traps: an active bound) a second solve with
// the on-bound parameters held, keeping the better of the two.
int solve_impl(ident_lsq *p, const ident_lsq_opts *o, double *x, ident_lsq_summary *s, dyn_err *err) {
  const auto t0 = std::chrono::steady_clock::now();
  p->fd_rel_step = o->fd_rel_step;
  p->loss = o->loss;
  p->loss_scale = o->loss_scale;
  reset_counters(p->cache);
  std::vector<int> held = held_indices(p);
  s->n_free = p->n - static_cast<int>(held.size());
  std::vector<double> x1(x, x + p->n);
  solve_result r1;
  if (s->n_free == 0) {
    double cost = 0;
    if (!evaluate_at(p, x1.data(), o->loss, o->loss_scale, &cost, nullptr, nullptr)) {
      r1.termination = IDENT_LSQ_FAILURE;
      r1.message = "residual evaluation failed at the start";
      r1.status = "USER_FAILURE";
    } else {
      r1.termination = IDENT_LSQ_CONVERGENCE;
      r1.message = "all parameters held: nothing to solve";
      r1.status = "CONVERGENCE";
      r1.initial_cost = r1.final_cost = cost;
    }
  } else {
    r1 = run_solve(p, o, x1.data(), held, o->max_time_s, o->bound_resolve != 0);
  }
  s->initial_cost = r1.initial_cost;
  s->first_solve_cost = r1.final_cost;
  s->iterations = r1.iterations;
  solve_result kept = r1;
  std::vector<double> xbest = x1;
  if (r1.termination == IDENT_LSQ_FAILURE) xbest.assign(x, x + p->n);
  fill_bound_state(p, xbest.data(), o->bound_tol);
  std::vector<int> held2 = held;
  for (int j = 0; j < p->n; j++)
    if (p->bound_state[j] != 0) held2.push_back(j);
  std::sort(held2.begin(), held2.end());
  // Seconds left of the limit (0: no limit, <= 0 with a limit: none left).
  auto left = [&] { return o->max_time_s > 0 ? o->max_time_s - seconds_since(t0) : 0.0; };
  auto take = [&](const solve_result &r, const std::vector<double> &xr) {
    kept = r;
    kept.initial_cost = r1.initial_cost;
    xbest = xr;
    fill_bound_state(p, xbest.data(), o->bound_tol);
  };
  const double left2 = left();
  if (o->bound_resolve && r1.termination != IDENT_LSQ_FAILURE && r1.termination != IDENT_LSQ_TIME_LIMIT &&
      held2.size() > held.size() && static_cast<int>(held2.size()) < p->n && (o->max_time_s <= 0 || left2 > 0)) {
    std::vector<double> x2 = x1;
    solve_result r2 = run_solve(p, o, x2.data(), held2, left2);
    s->second_solve_run = 1;
    s->iterations += r2.iterations;
    if (r2.termination != IDENT_LSQ_FAILURE && r2.final_cost < r1.final_cost) {
      s->second_solve_kept = 1;
      take(r2, x2);
    }
  }
  // A first solve handed over early is finished when the re-solve did not
  // take over; a kept re-solve whose held bounds the gradient would leave is
  // continued with them free. Either way the better result is kept.
  const bool kkt_wrong = s->second_solve_kept && count_kkt_wrong(p, xbest.data(), o) > 0;
  const double left3 = left();
  if (((r1.handed_over && !s->second_solve_kept) || kkt_wrong) && kept.termination != IDENT_LSQ_TIME_LIMIT &&
      (o->max_time_s <= 0 || left3 > 0)) {
    std::vector<double> x3 = xbest;
    solve_result r3 = run_solve(p, o, x3.data(), held, left3);
    s->iterations += r3.iterations;
    if (r3.termination != IDENT_LSQ_FAILURE && (r3.final_cost < kept.final_cost || !s->second_solve_kept)) {
      s->second_solve_kept = 0;
      take(r3, x3);
    }
  }
  std::copy(xbest.begin(), xbest.end(), x);
  p->solved = true;
  s->termination = kept.termination;
  copy_message(s->message, sizeof s->message, kept.message);
  copy_message(s->solver_status, sizeof s->solver_status, kept.status);
  s->final_cost = kept.termination == IDENT_LSQ_FAILURE ? r1.initial_cost : kept.final_cost;
  for (int j = 0; j < p->n; j++) s->n_at_bound += p->bound_state[j] != 0;
  if (s->n_at_bound > 0 && kept.termination != IDENT_LSQ_FAILURE) s->n_kkt_wrong = count_kkt_wrong(p, x, o);
  s->residual_evaluations = p->cache.residual_evals;
  s->jacobian_evaluations = p->cache.jacobian_evals;
  s->residual_calls = p->cache.residual_calls;
  s->wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (kept.termination == IDENT_LSQ_CONVERGENCE) return DYN_OK;
  const bool stopped = kept.termination == IDENT_LSQ_MAX_ITERATIONS || kept.termination == IDENT_LSQ_TIME_LIMIT;
  return dyn_err_set(err, stopped ? DYN_ENOCONV : DYN_ESOLVER,
                     "ident_lsq_solve: Ceres %s after %d iterations: %s (%s)", s->solver_status, s->iterations,
                     s->message, ident_lsq_hint(kept.termination));
}

int check_cov_options(const ident_lsq_cov_opts *o, dyn_err *err) {
  if (!(o->sigma2 >= 0 && std::isfinite(o->sigma2)))
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq_covariance: sigma2 %g must be finite and >= 0 (0: estimate)",
                       o->sigma2);
  if (!(o->rcond > 0 && o->rcond < 1))
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq_covariance: rcond %g is out of range (allowed (0, 1))", o->rcond);
  if (!(o->null_tol > 0 && o->null_tol < 1))
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq_covariance: null_tol %g is out of range (allowed (0, 1))",
                       o->null_tol);
  return DYN_OK;
}

// Pseudo-inverse of J^T J over the free columns by an SVD of the
// column-scaled Jacobian (scaling makes the rank decision independent of
// the parameters' units; the SVD of J, not an eigen-analysis of J^T J, keeps
// singular values down to rcond ~ 1e-8 resolvable in double precision).
int covariance_impl(ident_lsq *p, const double *x_in, const ident_lsq_cov_opts *o, double *cov, int *flags,
                    ident_lsq_cov_info *info, dyn_err *err) {
  const int n = p->n, m = p->m;
  std::vector<double> x(x_in, x_in + n);
  double cost = 0;
  ceres::CRSMatrix crs;
  reset_counters(p->cache);
  if (!evaluate_at(p, x.data(), p->loss, p->loss_scale, &cost, nullptr, &crs))
    return dyn_err_set(err, DYN_ESOLVER, "ident_lsq_covariance: the residual or Jacobian callback failed at x");
  std::vector<int> freeidx;
  for (int j = 0; j < n; j++)
    if (!p->held[j]) freeidx.push_back(j);
  const int k = static_cast<int>(freeidx.size());
  Eigen::MatrixXd Jfull = Eigen::MatrixXd::Zero(m, n);
  for (int i = 0; i < crs.num_rows; i++)
    for (int q = crs.rows[i]; q < crs.rows[i + 1]; q++) Jfull(i, crs.cols[q]) = crs.values[q];
  Eigen::MatrixXd A(m, k);
  Eigen::VectorXd d(k);
  for (int c = 0; c < k; c++) {
    A.col(c) = Jfull.col(freeidx[c]);
    d(c) = A.col(c).norm();
    if (d(c) > 0) A.col(c) /= d(c);
    else d(c) = 1;  // a zero column stays zero: a null direction
  }
  int rank = 0;
  Eigen::MatrixXd Cs = Eigen::MatrixXd::Zero(k, k);
  Eigen::VectorXd nullpart = Eigen::VectorXd::Zero(k);
  double kept_rcond = 0;
  if (k > 0) {
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinV);
    const Eigen::VectorXd &sv = svd.singularValues();
    const Eigen::MatrixXd &V = svd.matrixV();
    const double smax = sv.size() > 0 ? sv(0) : 0.0;
    for (int l = 0; l < sv.size(); l++) {
      if (smax > 0 && sv(l) > o->rcond * smax) {
        Cs += V.col(l) * V.col(l).transpose() / (sv(l) * sv(l));
        rank++;
        kept_rcond = sv(l) / smax;
      }
    }
    for (int l = rank; l < k; l++) nullpart += V.col(l).cwiseAbs2();
  }
  double sigma2 = o->sigma2;
  if (sigma2 == IDENT_SIGMA2_ESTIMATE) {
    if (m <= rank)
      return dyn_err_set(err, DYN_ERANGE,
                         "ident_lsq_covariance: cannot estimate sigma2 with %d residuals and rank %d (need m > rank)",
                         m, rank);
    sigma2 = 2.0 * cost / (m - rank);
  }
  if (cov) {
    std::fill(cov, cov + static_cast<size_t>(n) * n, 0.0);
    for (int a = 0; a < k; a++)
      for (int b = 0; b < k; b++)
        cov[static_cast<size_t>(freeidx[a]) * n + freeidx[b]] = sigma2 * Cs(a, b) / (d(a) * d(b));
  }
  int nundet = 0;
  for (int j = 0; j < n; j++)
    if (flags) flags[j] = p->held[j] ? IDENT_PARAM_HELD : IDENT_PARAM_DETERMINED;
  for (int c = 0; c < k; c++) {
    if (nullpart(c) > o->null_tol) {
      nundet++;
      if (flags) flags[freeidx[c]] = IDENT_PARAM_UNDETERMINED;
    }
  }
  if (info) {
    info->rank = rank;
    info->n_undetermined = nundet;
    info->sigma2 = sigma2;
    info->rcond = kept_rcond;
  }
  return DYN_OK;
}

// Exceptions must not cross into C: every entry point runs its body here.
template <class F>
int guarded(const char *fn, dyn_err *err, F &&body) {
  try {
    return body();
  } catch (const std::bad_alloc &) {
    return dyn_err_set(err, DYN_ENOMEM, "%s: out of memory", fn);
  } catch (const std::exception &e) {
    return dyn_err_set(err, DYN_EINTERNAL, "%s: Ceres raised an exception: %s", fn, e.what());
  } catch (...) {
    return dyn_err_set(err, DYN_EINTERNAL, "%s: Ceres raised an unknown exception", fn);
  }
}

}  // namespace

extern "C" {

void ident_lsq_opts_init(ident_lsq_opts *o) {
  if (!o) return;
  o->method = IDENT_LSQ_LM;
  o->loss = IDENT_LOSS_NONE;
  o->loss_scale = 1.0;
  o->max_iterations = IDENT_LSQ_MAX_ITER_DEFAULT;
  o->function_tolerance = IDENT_LSQ_FTOL_DEFAULT;
  o->gradient_tolerance = IDENT_LSQ_GTOL_DEFAULT;
  o->parameter_tolerance = IDENT_LSQ_XTOL_DEFAULT;
  o->threads = 1;
  o->fd_rel_step = IDENT_LSQ_FD_REL_STEP_DEFAULT;
  o->bound_resolve = 1;
  o->bound_tol = IDENT_LSQ_BOUND_TOL_DEFAULT;
  o->max_time_s = 0;
  o->cost_change_stop = 0;
  o->on_iteration = nullptr;
  o->on_iteration_user = nullptr;
}

void ident_lsq_cov_opts_init(ident_lsq_cov_opts *o) {
  if (!o) return;
  o->sigma2 = IDENT_SIGMA2_ESTIMATE;
  o->rcond = IDENT_LSQ_COV_RCOND_DEFAULT;
  o->null_tol = IDENT_LSQ_COV_NULL_TOL_DEFAULT;
}

const char *ident_lsq_hint(int t) {
  switch (t) {
    case IDENT_LSQ_CONVERGENCE: return "";
    case IDENT_LSQ_MAX_ITERATIONS:
      return "the estimate is the best point found; raise the iteration limit or start closer to the solution (e.g. the CE "
             "start)";
    case IDENT_LSQ_FAILURE:
      return "the residuals could not be evaluated at the start or the linear algebra failed; check that the "
             "start is inside the model's valid range and the residuals are finite";
    case IDENT_LSQ_NOT_RUN: return "no solve has run";
    case IDENT_LSQ_TIME_LIMIT: return "the estimate is the best point found when the time limit was reached; allow more time";
    default: return "";
  }
}

const char *ident_lsq_termination_name(int t) {
  switch (t) {
    case IDENT_LSQ_CONVERGENCE: return "convergence";
    case IDENT_LSQ_MAX_ITERATIONS: return "iteration limit reached";
    case IDENT_LSQ_FAILURE: return "failure";
    case IDENT_LSQ_NOT_RUN: return "not run";
    case IDENT_LSQ_TIME_LIMIT: return "time limit reached";
    default: return "unknown termination";
  }
}

int ident_lsq_create(int n, int m, ident_residual_fn res, ident_jacobian_fn jac, void *user, ident_lsq **out,
                     dyn_err *err) {
  if (!out) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_create: out is NULL");
  *out = nullptr;
  if (n < 1 || m < 1)
    return dyn_err_set(err, DYN_EINVAL, "ident_lsq_create: n = %d, m = %d (both must be >= 1)", n, m);
  if (!res) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_create: the residual callback is NULL");
  return guarded("ident_lsq_create", err, [&]() -> int {
    silence_glog();
    std::unique_ptr<ident_lsq> p = std::make_unique<ident_lsq>();
    p->n = n;
    p->m = m;
    p->res = res;
    p->jac = jac;
    p->user = user;
    p->lo.assign(n, -kInf);
    p->hi.assign(n, kInf);
    p->held.assign(n, 0);
    p->bound_state.assign(n, 0);
    p->fd_work.assign(static_cast<size_t>(n) + 3 * static_cast<size_t>(m), 0.0);
    p->cache.x.assign(n, 0.0);
    p->cache.r.assign(m, 0.0);
    p->cache.J.assign(static_cast<size_t>(m) * n, 0.0);
    p->rows.reserve(m);
    for (int i = 0; i < m; i++) p->rows.push_back(std::make_unique<residual_row>(p.get(), i));
    *out = p.release();
    return DYN_OK;
  });
}

int ident_lsq_set_bounds(ident_lsq *p, const double *lower, const double *upper, dyn_err *err) {
  if (!p) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_set_bounds: handle is NULL");
  for (int j = 0; j < p->n; j++) {
    const double lo = lower ? lower[j] : -kInf, hi = upper ? upper[j] : kInf;
    if (std::isnan(lo) || std::isnan(hi) || !(lo < hi) || lo == kInf || hi == -kInf)
      return dyn_err_set(err, DYN_EINVAL, "ident_lsq_set_bounds: parameter %d: bounds [%g, %g] (need lower < upper)",
                         j, lo, hi);
  }
  for (int j = 0; j < p->n; j++) {
    p->lo[j] = lower ? lower[j] : -kInf;
    p->hi[j] = upper ? upper[j] : kInf;
  }
  return DYN_OK;
}

int ident_lsq_set_constant(ident_lsq *p, const int *held, dyn_err *err) {
  if (!p) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_set_constant: handle is NULL");
  for (int j = 0; j < p->n; j++) p->held[j] = held ? (held[j] != 0) : 0;
  return DYN_OK;
}

int ident_lsq_solve(ident_lsq *p, const ident_lsq_opts *o, double *x, ident_lsq_summary *s, dyn_err *err) {
  ident_lsq_summary local;
  if (!s) s = &local;
  std::memset(s, 0, sizeof *s);
  s->termination = IDENT_LSQ_NOT_RUN;
  std::snprintf(s->solver_status, sizeof s->solver_status, "NOT_RUN");
  if (!p || !x) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_solve: %s is NULL", p ? "x" : "handle");
  ident_lsq_opts def;
  if (!o) {
    ident_lsq_opts_init(&def);
    o = &def;
  }
  int rc = check_options(o, err);
  if (rc == DYN_OK) rc = check_start(p, x, err);
  if (rc != DYN_OK) return rc;
  return guarded("ident_lsq_solve", err, [&]() { return solve_impl(p, o, x, s, err); });
}

int ident_lsq_get_bound_state(const ident_lsq *p, int *state, dyn_err *err) {
  if (!p || !state) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_get_bound_state: %s is NULL", p ? "state" : "handle");
  if (!p->solved) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_get_bound_state: no solve has run yet");
  std::copy(p->bound_state.begin(), p->bound_state.end(), state);
  return DYN_OK;
}

int ident_lsq_covariance(ident_lsq *p, const double *x, const ident_lsq_cov_opts *o, double *cov, int *flags,
                         ident_lsq_cov_info *info, dyn_err *err) {
  if (!p || !x) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_covariance: %s is NULL", p ? "x" : "handle");
  ident_lsq_cov_opts def;
  if (!o) {
    ident_lsq_cov_opts_init(&def);
    o = &def;
  }
  int rc = check_cov_options(o, err);
  if (rc != DYN_OK) return rc;
  for (int j = 0; j < p->n; j++)
    if (!std::isfinite(x[j])) return dyn_err_set(err, DYN_EINVAL, "ident_lsq_covariance: x[%d] is not finite", j);
  return guarded("ident_lsq_covariance", err, [&]() { return covariance_impl(p, x, o, cov, flags, info, err); });
}

void ident_lsq_free(ident_lsq **p) {
  if (!p || !*p) return;
  delete *p;
  *p = nullptr;
}

}  // extern "C"
