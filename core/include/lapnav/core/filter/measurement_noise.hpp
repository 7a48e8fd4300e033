#pragma once
// A tool's measurement noise learned from its own samples (docs/architecture.md "The pose
// filter's noise"). An EM tracker's noise grows towards the edge of the field and near metal,
// often while the device's quality value still reads nominal.
//
// The samples are taken in blocks of 8 in a row (0.2 s at 40 Hz). Over so short a span a hand
// tool's motion is a quadratic in time to well within its noise, so each block's least-squares
// quadratic, fitted per axis at the samples' own times, leaves residuals of noise alone, whose
// sum of squares over the block is sigma^2 times chi-square with (8 - 3) degrees of freedom
// per axis. The estimate pools the blocks of a sliding window:
//   sigma^2 = sum of the blocks' sums / their degrees of freedom.
// A block whose sum lies beyond its 0.999 quantile, judged against the window's lower quartile
// of blocks, holds a spike or a sudden move: it is left out, and the mean of those kept is corrected for
// what the cut takes from noise alone, P(chi2_k <= u) / P(chi2_(k+2) <= u). As efficient as the
// sample variance with 5 of every 8 samples, and independent blocks, so the window's estimate
// has a relative spread of about 1 / sqrt(2 * its degrees of freedom).
//
// It reads only the samples, never the filter's state or innovations, so it is apart from the
// filter's manoeuvre detection (pose_filter.hpp), which reads only innovations: the filter
// cannot take noise for motion by opening its process noise, nor motion for noise.
//
// One sigma for the three axes (isotropic), because the filter's covariance is one matrix
// shared by the three axes; pooling them also triples the degrees of freedom, so the same
// window wanders less. Orientation: the rotation vectors of the block's samples in the tangent
// space of its first, log(q_0^-1 q_i), linear in time under constant body rate; a 5-DOF sensor
// counts only their first two components (its roll is a convention).
//
// A gap longer than max_spacing, or a step back in time, starts the block afresh.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

namespace lapnav::core {

struct ToolSample;

struct MeasurementNoiseConfig {
  std::size_t window_samples = 160;  // samples in the window (4 s at 40 Hz), whole blocks
  std::int64_t max_spacing_ns = 500'000'000;
  bool five_dof = false;
};

// Per-axis standard deviations as learned, before any floor or ceiling; empty until half the
// window holds blocks.
struct LearnedNoise {
  std::optional<double> position_sigma_mm, rotation_sigma_rad;
};

class MeasurementNoise {
 public:
  static constexpr std::size_t kBlock = 8;

  explicit MeasurementNoise(const MeasurementNoiseConfig& config);
  void add(const ToolSample& s);  // a valid sample, in time order
  const LearnedNoise& learned() const { return learned_; }

 private:
  // The sums of squared residuals of the last blocks, oldest overwritten first.
  class Window {
   public:
    Window(std::size_t blocks, int axes);
    void add(double sum_of_squares);
    bool ready() const { return 2 * count_ >= sums_.size(); }  // half full
    std::optional<double> sigma() const;                       // per axis, once ready
    int axes() const { return axes_; }

   private:
    int axes_;
    double reference_to_limit_, correction_;  // the cut at the 0.999 quantile, over the lower quartile
    std::vector<double> sums_;
    mutable std::vector<double> scratch_;
    std::size_t next_ = 0, count_ = 0;
  };
  struct Sample {
    std::int64_t t_ns = 0;
    bool has_position = false, has_orientation = false;
    Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  };
  void add_block();

  MeasurementNoiseConfig config_;
  std::array<Sample, kBlock> block_;
  std::size_t held_ = 0;
  Window position_, rotation_;
  LearnedNoise learned_;
};

}  // namespace lapnav::core
