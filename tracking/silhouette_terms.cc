#include "tracking/silhouette_terms.h"

#include <array>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Cholesky>
#include <ceres/jet.h>

#include "core/camera.h"
#include "core/worker_pool.h"

namespace mocap {
namespace {

// Pixel of a world point and d pixel / d point (2 x 3); false behind the camera.
bool ProjectWithJacobian(const Camera& camera, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& point,
                         Eigen::Vector2d* pixel, Eigen::Matrix<double, 2, 3>* jacobian) {
  using Jet3 = ceres::Jet<double, 3>;
  const Eigen::Vector3d in_camera = camera.cam_from_world * point;
  if (in_camera.z() <= 1e-3) return false;
  if (jacobian == nullptr) {
    *pixel = ProjectToImage(camera.intrinsics, in_camera);
    return true;
  }
  const Vector3<Jet3> jet(Jet3(in_camera.x(), 0), Jet3(in_camera.y(), 1), Jet3(in_camera.z(), 2));
  const Eigen::Matrix<Jet3, 2, 1> projected = ProjectToImage(camera.intrinsics, jet);
  Eigen::Matrix<double, 2, 3> d_pixel_d_camera;
  d_pixel_d_camera.row(0) = projected[0].v.transpose();
  d_pixel_d_camera.row(1) = projected[1].v.transpose();
  *jacobian = d_pixel_d_camera * rotation;
  *pixel = Eigen::Vector2d(projected[0].a, projected[1].a);
  return true;
}

// A robust loss ρ(s) of the squared norm s, and ρ'(s).
struct Robust {
  enum Kind { kHuber, kCauchy } kind;
  double a;  // scale: Huber's threshold, Cauchy's b = a²
  void Evaluate(double s, double* rho, double* rho1) const {
    const double b = a * a;
    if (kind == kHuber) {
      if (s <= b) {
        *rho = s, *rho1 = 1;
      } else {
        const double r = std::sqrt(s);
        *rho = 2 * a * r - b, *rho1 = a / r;
      }
    } else {
      *rho = b * std::log1p(s / b), *rho1 = 1 / (1 + s / b);
    }
  }
};

// r̃ = √ρ(|r|²) r/|r| for a residual of dimension D and its Jacobian rows J (D x n, row-major,
// in place): dr̃ = [ρ'|r|/√ρ · uuᵀ + √ρ/|r| · (I − uuᵀ)] dr with u = r/|r|.
template <int D>
void ApplyRobust(const Robust& robust, double* residual, double* jacobian, int n) {
  Eigen::Map<Eigen::Matrix<double, D, 1>> r(residual);
  const double s = r.squaredNorm();
  if (s < 1e-18) return;  // ρ'(0) = 1: the residual is its own
  double rho = 0, rho1 = 0;
  robust.Evaluate(s, &rho, &rho1);
  const double norm = std::sqrt(s), root = std::sqrt(rho);
  const Eigen::Matrix<double, D, 1> u = r / norm;
  if (jacobian != nullptr) {
    const Eigen::Matrix<double, D, D> uu = u * u.transpose();
    const Eigen::Matrix<double, D, D> map =
        (rho1 * norm / root) * uu + (root / norm) * (Eigen::Matrix<double, D, D>::Identity() - uu);
    Eigen::Map<Eigen::Matrix<double, D, Eigen::Dynamic, Eigen::RowMajor>> rows(jacobian, D, n);
    rows = (map * rows).eval();
  }
  r = root * u;
}

// Each residual r̃ (D values) as evaluated: the model point it depends on and its derivative
// with respect to that point, ã (D x 3), both after the robust loss.
template <int D>
using PointRows = Eigen::Matrix<double, D, 3, Eigen::RowMajor>;

class SilhouetteCost : public ceres::CostFunction {
  // The evaluation's work comes in kPieces pieces, two passes of them (the views, then the
  // points), run on the shared worker pool; each piece sums into its own totals, added in piece
  // order, so that the result is the same on any number of threads.
  static constexpr int kPieces = 2;
  // Each piece's buffers, kept from evaluation to evaluation: memory freshly allocated on a worker
  // thread each time came back through page faults, which made two threads slower than one. So
  // one cost is evaluated by one caller at a time (the fits' Ceres solvers run on one thread).
  struct Scratch {
    std::vector<Eigen::Vector2d> pixels;
    std::vector<char> visible, have;
    std::vector<Eigen::Matrix<double, 2, 3>> d_pixel;
    std::vector<Eigen::Matrix3d> informations;
    std::vector<Eigen::Vector3d> gradients;
    double squared_norm = 0;
    Eigen::MatrixXd normal, run_normal;
    Eigen::VectorXd gradient, run_gradient;
  };
 public:
  SilhouetteCost(PointFunction function, std::vector<int> block_sizes, std::vector<const SilhouetteView*> views,
                 std::vector<std::vector<int>> matches, int num_points, const TrackerOptions& options,
                 double coverage_loss_px, SilhouetteForm form)
      : function_(std::move(function)),
        block_sizes_(std::move(block_sizes)),
        n_(0),
        views_(std::move(views)),
        matches_(std::move(matches)),
        num_points_(num_points),
        inside_weight_(options.inside_weight),
        coverage_weight_(options.coverage_weight),
        inside_loss_{Robust::kHuber, options.inside_loss_px * options.inside_weight},
        coverage_loss_{Robust::kCauchy, coverage_loss_px * options.coverage_weight},
        coverage_rows_(options.coverage_along_normal ? 1 : 2),
        form_(form),
        threads_(options.threads) {
    for (int size : block_sizes_) {
      mutable_parameter_block_sizes()->push_back(size);
      n_ += size;
    }
    int rows = 0;
    for (size_t v = 0; v < views_.size(); ++v) {
      row_offsets_.push_back(rows);
      rotations_.push_back(views_[v]->GetCamera().cam_from_world.rotation.toRotationMatrix());
      rows += (inside_weight_ > 0 ? num_points_ : 0) +
              (coverage_weight_ > 0 ? coverage_rows_ * static_cast<int>(matches_[v].size()) : 0);
    }
    num_rows_ = rows;
    set_num_residuals(form_ == SilhouetteForm::kRows ? rows : n_ + 1);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    // The blocks side by side, as the point function takes them.
    const double* x = parameters[0];
    std::vector<double> joined;
    if (block_sizes_.size() > 1) {
      for (size_t b = 0; b < block_sizes_.size(); ++b) joined.insert(joined.end(), parameters[b], parameters[b] + block_sizes_[b]);
      x = joined.data();
    }
    bool need = false;
    for (size_t b = 0; jacobians != nullptr && b < block_sizes_.size(); ++b) need = need || jacobians[b] != nullptr;
    Eigen::Matrix3Xd points;
    // Kept from call to call (per thread): a fresh 3P x n matrix each time costs page faults.
    thread_local Eigen::MatrixXd point_jacobian;
    function_(x, &points, need ? &point_jacobian : nullptr);
    if (form_ == SilhouetteForm::kRows) {
      EvaluateRows(points, point_jacobian, need, residuals, jacobians);
    } else {
      EvaluateNormal(points, point_jacobian, need, residuals, jacobians);
    }
    return true;
  }

 private:
  // Every residual row, and its Jacobian row when `need`.
  void EvaluateRows(const Eigen::Matrix3Xd& points, const Eigen::MatrixXd& point_jacobian, bool need, double* residuals,
                    double** jacobians) const {
    // One block writes its Jacobian in place; several share a scratch one, split at the end.
    const bool in_place = need && block_sizes_.size() == 1;
    std::vector<double> scratch;
    if (need && !in_place) scratch.resize(static_cast<size_t>(num_rows_) * n_);
    double* jacobian = in_place ? jacobians[0] : (need ? scratch.data() : nullptr);
    for (size_t v = 0; v < views_.size(); ++v) {
      int row = row_offsets_[v];
      ForEachResidual(v, points, need, &scratch_[0], [&](int i, auto residual, const auto& rows) {
        constexpr int D = decltype(residual)::RowsAtCompileTime;
        Eigen::Map<Eigen::Matrix<double, D, 1>>(residuals + row) = residual;
        if (need) {
          using RowMajor = Eigen::Matrix<double, D, Eigen::Dynamic, Eigen::RowMajor>;
          Eigen::Map<RowMajor>(jacobian + static_cast<size_t>(row) * n_, D, n_).noalias() =
              rows.lazyProduct(point_jacobian.middleRows<3>(3 * i));
        }
        row += D;
      });
    }
    if (need && !in_place) SplitIntoBlocks(scratch.data(), num_rows_, jacobians);
  }

  // The same Gauss-Newton model in n + 1 rows (see SilhouetteForm::kNormal).
  void EvaluateNormal(const Eigen::Matrix3Xd& points, const Eigen::MatrixXd& point_jacobian, bool need, double* residuals,
                      double** jacobians) const {
    // Per model point, Σ ãᵀã and Σ ãᵀr̃ over the residuals that depend on it, in every view
    // (a piece per share of the views).
    const int num_views = static_cast<int>(views_.size());
    WorkerPool::Shared().Run(kPieces, threads_, [&](int piece) {
      Scratch& totals = scratch_[piece];
      totals.informations.assign(need ? num_points_ : 0, Eigen::Matrix3d::Zero());
      totals.gradients.assign(need ? num_points_ : 0, Eigen::Vector3d::Zero());
      // Summed here and stored once: writing a shared array's neighbouring entries from two
      // threads for every residual would pass their cache line back and forth.
      double squared_norm = 0;
      const auto [first, last] = EvenShare(num_views, piece, kPieces);
      for (int v = first; v < last; ++v) {
        ForEachResidual(v, points, need, &totals, [&](int i, auto residual, const auto& rows) {
          squared_norm += residual.squaredNorm();
          if (need) {
            totals.informations[i].noalias() += rows.transpose() * rows;
            totals.gradients[i].noalias() += rows.transpose() * residual;
          }
        });
      }
      totals.squared_norm = squared_norm;
    });
    double squared_norm = 0;
    for (const Scratch& totals : scratch_) squared_norm += totals.squared_norm;
    Eigen::Map<Eigen::VectorXd> out(residuals, n_ + 1);
    if (!need) {
      out.setZero();
      out[n_] = std::sqrt(squared_norm);
      return;
    }
    std::vector<Eigen::Matrix3d>& informations = scratch_[0].informations;
    std::vector<Eigen::Vector3d>& gradients = scratch_[0].gradients;
    for (int piece = 1; piece < kPieces; ++piece) {
      for (int i = 0; i < num_points_; ++i) {
        informations[i] += scratch_[piece].informations[i];
        gradients[i] += scratch_[piece].gradients[i];
      }
    }
    // JᵀJ = Σ_i J_iᵀ M_i J_i and Jᵀr̃ = Σ_i J_iᵀ g_i over the points with residuals that move
    // (M_i ≠ 0; a point deep inside every silhouette has none) and each point's non-zero columns
    // (the parameters that move it: a leg's point is not moved by an arm's joints). A run of points
    // with the same columns (a point function lists points moved by the same bones together) is
    // summed in a dense m x m block, added into JᵀJ once. A piece per share of the points.
    WorkerPool::Shared().Run(kPieces, threads_, [&](int piece) {
      Eigen::MatrixXd& normal = scratch_[piece].normal;
      Eigen::VectorXd& gradient = scratch_[piece].gradient;
      normal.setZero(n_, n_);
      gradient.setZero(n_);
      std::vector<int> columns(n_), run_columns;
      Eigen::Matrix<double, Eigen::Dynamic, 3> moved(n_, 3);  // J_iᵀ over the non-zero columns
      Eigen::Matrix<double, 3, Eigen::Dynamic> weighted(3, n_);
      Eigen::MatrixXd& run_normal = scratch_[piece].run_normal;
      Eigen::VectorXd& run_gradient = scratch_[piece].run_gradient;
      run_normal.setZero(n_, n_);
      run_gradient.setZero(n_);
      const auto add_run = [&]() {
        const int m = static_cast<int>(run_columns.size());
        for (int b = 0; b < m; ++b) {
          gradient[run_columns[b]] += run_gradient[b];
          for (int a = b; a < m; ++a) normal(run_columns[a], run_columns[b]) += run_normal(a, b);
        }
        run_normal.topLeftCorner(m, m).setZero();
        run_gradient.head(m).setZero();
      };
      const auto [first, last] = EvenShare(num_points_, piece, kPieces);
      for (int i = first; i < last; ++i) {
        const Eigen::Matrix3d& information = informations[i];
        const Eigen::Vector3d& point_gradient = gradients[i];
        if (information.isZero(0.0) && point_gradient.isZero(0.0)) continue;
        const auto rows = point_jacobian.middleRows<3>(3 * i);
        int m = 0;
        for (int c = 0; c < n_; ++c) {
          if (rows(0, c) != 0 || rows(1, c) != 0 || rows(2, c) != 0) {
            columns[m] = c;
            moved.row(m++) = rows.col(c).transpose();
          }
        }
        if (m != static_cast<int>(run_columns.size()) || !std::equal(run_columns.begin(), run_columns.end(), columns.begin())) {
          add_run();
          run_columns.assign(columns.begin(), columns.begin() + m);
        }
        weighted.leftCols(m).noalias() = information * moved.topRows(m).transpose();
        const auto x = moved.col(0).head(m), y = moved.col(1).head(m), z = moved.col(2).head(m);
        for (int b = 0; b < m; ++b) {
          run_normal.col(b).head(m) += x * weighted(0, b) + y * weighted(1, b) + z * weighted(2, b);
        }
        run_gradient.head(m) += x * point_gradient.x() + y * point_gradient.y() + z * point_gradient.z();
      }
      add_run();
    });
    Eigen::MatrixXd& normal = scratch_[0].normal;
    Eigen::VectorXd& gradient = scratch_[0].gradient;
    for (int piece = 1; piece < kPieces; ++piece) {
      normal += scratch_[piece].normal;
      gradient += scratch_[piece].gradient;
    }
    normal.triangularView<Eigen::StrictlyUpper>() = normal.transpose();
    // JᵀJ = Pᵀ L D Lᵀ P: the rows R = √D Lᵀ P and z = √D⁻¹ L⁻¹ P Jᵀr̃ give RᵀR = JᵀJ, Rᵀz = Jᵀr̃.
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
    const Eigen::VectorXd d = ldlt.vectorD();
    const double floor = 1e-14 * std::max(1.0, d.cwiseAbs().maxCoeff());
    Eigen::MatrixXd upper = ldlt.matrixU();
    Eigen::MatrixXd square = Eigen::MatrixXd::Zero(n_ + 1, n_);
    Eigen::VectorXd z = ldlt.transpositionsP() * gradient;
    ldlt.matrixL().solveInPlace(z);
    for (int j = 0; j < n_; ++j) {
      if (d[j] > floor) {
        square.row(j) = std::sqrt(d[j]) * upper.row(j);
        z[j] /= std::sqrt(d[j]);
      } else {
        z[j] = 0;
      }
    }
    const Eigen::PermutationMatrix<Eigen::Dynamic> permutation(ldlt.transpositionsP());
    square.topRows(n_) = (square.topRows(n_) * permutation).eval();
    out.head(n_) = z;
    out[n_] = std::sqrt(std::max(0.0, squared_norm - z.squaredNorm()));  // the part no step can change
    std::vector<double> row_major(static_cast<size_t>(n_ + 1) * n_);
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(row_major.data(), n_ + 1, n_) = square;
    SplitIntoBlocks(row_major.data(), n_ + 1, jacobians);
  }

  // A row-major Jacobian of `rows` x n into the parameter blocks' Jacobians.
  void SplitIntoBlocks(const double* joined, int rows, double** jacobians) const {
    int column = 0;
    for (size_t b = 0; b < block_sizes_.size(); ++b) {
      if (jacobians[b] != nullptr) {
        for (int row = 0; row < rows; ++row) {
          std::copy_n(joined + static_cast<size_t>(row) * n_ + column, block_sizes_[b],
                      jacobians[b] + static_cast<size_t>(row) * block_sizes_[b]);
        }
      }
      column += block_sizes_[b];
    }
  }

  // Calls emit(point, r̃, ã) for each residual of view v in row order: r̃ a D-vector, ã its
  // derivative with respect to the point (D x 3, zero unless `need`).
  template <typename Emit>
  void ForEachResidual(int v, const Eigen::Matrix3Xd& points, bool need, Scratch* scratch, Emit emit) const {
    const SilhouetteView& view = *views_[v];
    const Camera& camera = view.GetCamera();
    const int num_points = static_cast<int>(points.cols());
    std::vector<Eigen::Vector2d>& pixels = scratch->pixels;
    std::vector<char>& visible = scratch->visible;
    pixels.resize(num_points);
    visible.resize(num_points);
    for (int i = 0; i < num_points; ++i) {
      visible[i] = ProjectWithJacobian(camera, rotations_[v], points.col(i), &pixels[i], nullptr);
      if (!visible[i]) pixels[i] = Eigen::Vector2d(-1e4, -1e4);
    }
    // d pixel / d point, computed only for the points whose residuals have a gradient (a point
    // deep inside the silhouette has none, unless a contour sample is matched to it).
    std::vector<Eigen::Matrix<double, 2, 3>>& d_pixel = scratch->d_pixel;
    std::vector<char>& have = scratch->have;
    d_pixel.resize(need ? num_points : 0);
    have.assign(need ? num_points : 0, 0);
    const auto d_pixel_of = [&](int i) -> const Eigen::Matrix<double, 2, 3>& {
      if (!have[i]) {
        Eigen::Vector2d pixel;
        if (!visible[i] || !ProjectWithJacobian(camera, rotations_[v], points.col(i), &pixel, &d_pixel[i])) d_pixel[i].setZero();
        have[i] = 1;
      }
      return d_pixel[i];
    };
    if (inside_weight_ > 0) {
      for (int i = 0; i < num_points; ++i) {
        double dx = 0, dy = 0;
        Eigen::Matrix<double, 1, 1> residual(inside_weight_ * view.OutsideDistance(pixels[i].x(), pixels[i].y(), &dx, &dy));
        PointRows<1> rows = PointRows<1>::Zero();
        if (need && (dx != 0 || dy != 0)) rows = inside_weight_ * (Eigen::RowVector2d(dx, dy) * d_pixel_of(i));
        ApplyRobust<1>(inside_loss_, residual.data(), need ? rows.data() : nullptr, 3);
        emit(i, residual, rows);
      }
    }
    if (coverage_weight_ > 0) {
      const std::vector<Eigen::Vector2d>& samples = view.ContourSamples();
      const std::vector<Eigen::Vector2d>& normals = view.ContourNormals();
      for (size_t k = 0; k < matches_[v].size(); ++k) {
        const int i = matches_[v][k];
        if (coverage_rows_ == 1) {
          // Only across the outline: sliding along it costs nothing, so the sparse model points
          // do not bias the fit towards wherever they happen to lie.
          const Eigen::Vector2d& normal = normals[k];
          Eigen::Matrix<double, 1, 1> residual(coverage_weight_ * normal.dot(pixels[i] - samples[k]));
          PointRows<1> rows = PointRows<1>::Zero();
          if (need) rows = coverage_weight_ * (normal.transpose() * d_pixel_of(i));
          ApplyRobust<1>(coverage_loss_, residual.data(), need ? rows.data() : nullptr, 3);
          emit(i, residual, rows);
          continue;
        }
        Eigen::Vector2d residual = coverage_weight_ * (pixels[i] - samples[k]);
        PointRows<2> rows = PointRows<2>::Zero();
        if (need) rows = coverage_weight_ * d_pixel_of(i);
        ApplyRobust<2>(coverage_loss_, residual.data(), need ? rows.data() : nullptr, 3);
        emit(i, residual, rows);
      }
    }
  }

  PointFunction function_;
  std::vector<int> block_sizes_;
  int n_;
  std::vector<const SilhouetteView*> views_;
  std::vector<std::vector<int>> matches_;
  int num_points_;
  double inside_weight_, coverage_weight_;
  Robust inside_loss_, coverage_loss_;
  int coverage_rows_;
  SilhouetteForm form_;
  int threads_;
  mutable std::array<Scratch, kPieces> scratch_;
  int num_rows_ = 0;
  std::vector<int> row_offsets_;
  std::vector<Eigen::Matrix3d> rotations_;
};

}  // namespace

std::vector<std::vector<int>> Correspondences(const std::vector<const SilhouetteView*>& views,
                                              const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& normals,
                                              double outline_cosine, int threads) {
  std::vector<std::vector<int>> result(views.size());
  // A view at a time on the shared worker pool (each view's matches are its own).
  WorkerPool::Shared().Run(static_cast<int>(views.size()), threads, [&](int v) {
    const Camera& camera = views[v]->GetCamera();
    std::vector<Eigen::Vector2d> projected;
    std::vector<int> index;
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      const Eigen::Vector3d in_camera = camera.cam_from_world * Eigen::Vector3d(points.col(i));
      if (in_camera.z() <= 1e-3) continue;
      const Eigen::Vector3d normal_in_camera = camera.cam_from_world.rotation * Eigen::Vector3d(normals.col(i));
      if (std::abs(normal_in_camera.dot(in_camera.normalized())) > outline_cosine) continue;
      projected.push_back(ProjectToImage(camera.intrinsics, in_camera));
      index.push_back(static_cast<int>(i));
    }
    if (projected.empty()) return;
    for (const Eigen::Vector2d& sample : views[v]->ContourSamples()) {
      double best = std::numeric_limits<double>::infinity();
      int best_index = 0;
      for (size_t k = 0; k < projected.size(); ++k) {
        const double distance = (projected[k] - sample).squaredNorm();
        if (distance < best) best = distance, best_index = index[k];
      }
      result[v].push_back(best_index);
    }
  });
  return result;
}

ceres::CostFunction* MakeSilhouetteCost(PointFunction function, std::vector<int> block_sizes,
                                        const std::vector<const SilhouetteView*>& views, const Eigen::Matrix3Xd& points,
                                        const Eigen::Matrix3Xd& normals, const TrackerOptions& options,
                                        double coverage_loss_px, SilhouetteForm form) {
  return new SilhouetteCost(std::move(function), std::move(block_sizes), views,
                            Correspondences(views, points, normals, options.coverage_outline_cosine, options.threads),
                            static_cast<int>(points.cols()), options, coverage_loss_px, form);
}

}  // namespace mocap
