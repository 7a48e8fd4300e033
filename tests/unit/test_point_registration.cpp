// Fiducial registration (thesis eq. 4.15): a known transform is recovered exactly,
// far from the origin too; a reflection is never returned; degenerate configurations are
// refused and poor ones warned about; and over many noisy trials FRE and TRE follow
// Fitzpatrick, West and Maurer's predictions within 10 %.
#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "lapnav/core/geometry/rotation.hpp"
#include "lapnav/core/registration/point_registration.hpp"

namespace lapnav::core::registration {
namespace {

const Pose kTruth{Eigen::Quaterniond(Eigen::AngleAxisd(2.1, Eigen::Vector3d(0.3, -0.8, 0.5).normalized())),
                  Eigen::Vector3d(-412.5, 88.25, 1305.0)};

// Skin markers around an abdomen, in CT millimetres (LPS, a CT's origin far from the data).
std::vector<Eigen::Vector3d> abdomen_fiducials() {
  return {{-160, -310, -180}, {-40, -330, -175}, {80, -300, -185},
          {-150, -180, -120}, {70, -190, -110},  {-50, -260, -60}};
}

std::vector<Fiducial> named(const std::vector<Eigen::Vector3d>& p, const Pose& T = Pose::identity()) {
  std::vector<Fiducial> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    out.push_back({std::string(1, 'F').append(std::to_string(i + 1)), T.apply(p[i])});
  return out;
}

TEST(PointRegistration, AKnownTransformIsRecoveredExactlyFarFromTheOrigin) {
  std::vector<Eigen::Vector3d> ct = abdomen_fiducials();
  for (auto& p : ct) p += Eigen::Vector3d(1e5, -2e5, 3e5);  // coordinates in the hundreds of metres
  auto r = register_fiducials(named(ct), named(ct, kTruth));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_LT(translation_distance_mm(r.value().T_field_ct, kTruth), 1e-6);
  EXPECT_LT(rotation_distance_rad(r.value().T_field_ct, kTruth), 1e-11);
  EXPECT_LT(r.value().fre_rms_mm, 1e-6);
  EXPECT_TRUE(r.value().warnings.empty()) << r.value().warnings.front();
}

TEST(PointRegistration, AMirroredSetGivesARotationNeverAReflection) {
  const auto ct = abdomen_fiducials();
  std::vector<Eigen::Vector3d> mirrored;
  for (const auto& p : ct) mirrored.push_back(kTruth.apply(Eigen::Vector3d(-p.x(), p.y(), p.z())));
  auto fit = rigid_fit(ct, mirrored);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  EXPECT_NEAR(fit.value().rotation.toRotationMatrix().determinant(), 1.0, 1e-12);
  // The best proper rotation cannot fit a mirror image: the residual says so.
  auto r = register_fiducials(named(ct), named(mirrored));
  ASSERT_TRUE(r.ok());
  EXPECT_GT(r.value().fre_rms_mm, 10);
}

TEST(PointRegistration, DegenerateConfigurationsAreRefusedAndPoorOnesWarned) {
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {10, 0, 0}, {25, 0, 0}, {40, 0, 0}};
  auto collinear = register_fiducials(named(line), named(line, kTruth));
  ASSERT_FALSE(collinear.ok());
  EXPECT_EQ(collinear.error().kind, ErrorKind::ill_conditioned);
  EXPECT_EQ(collinear.error().message.rfind("the fiducials are nearly on one line", 0), 0u)
      << collinear.error().message;
  const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {10, 0, 0}};
  EXPECT_EQ(rigid_fit(two, two).error().message, "a rigid registration needs 3 or more paired points, got 2");
  std::vector<Eigen::Vector3d> bad = abdomen_fiducials();
  bad[2].y() = NAN;
  EXPECT_EQ(rigid_fit(bad, abdomen_fiducials()).error().message, "point 3 is not finite");
  // Nearly collinear (5 % off the line): accepted with a warning; coplanar: warned.
  const std::vector<Eigen::Vector3d> thin = {{0, 0, 0}, {50, 2, 0}, {100, -2.5, 1}, {150, 0.5, -2}};
  auto t = register_fiducials(named(thin), named(thin, kTruth));
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(t.value().warnings.back(),
            "the fiducials are nearly collinear: targets away from their line get large errors");
  const std::vector<Eigen::Vector3d> flat = {{0, 0, 0}, {100, 0, 0}, {0, 80, 0}, {100, 80, 1}, {50, 40, 0.5}};
  auto f = register_fiducials(named(flat), named(flat, kTruth));
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f.value().warnings.back(),
            "the fiducials are nearly coplanar: targets away from their plane get larger errors");
  auto three = register_fiducials(named({{0, 0, 0}, {90, 0, 0}, {0, 70, 30}}),
                                  named({{0, 0, 0}, {90, 0, 0}, {0, 70, 30}}, kTruth));
  ASSERT_TRUE(three.ok());
  EXPECT_EQ(three.value().warnings.front().rfind("3 fiducials: 4 or more", 0), 0u);
  EXPECT_FALSE(
      register_fiducials(named(abdomen_fiducials()), named(abdomen_fiducials()), {}, {.fle_rms_mm = 0.0}).ok());
}

TEST(PointRegistration, PairsByNameAndSaysWhatWasLeftOut) {
  const auto ct = abdomen_fiducials();
  auto field = named(ct, kTruth);
  std::swap(field[0], field[3]);
  field.pop_back();                                   // F6 not digitised
  field.push_back({"G9", Eigen::Vector3d(1, 2, 3)});  // a point with no CT partner
  auto r = register_fiducials(named(ct), field);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r.value().names.size(), 5u);
  EXPECT_LT(r.value().fre_rms_mm, 1e-9);
  EXPECT_EQ(r.value().warnings[0], "F6 is in the CT only: left out");
  EXPECT_EQ(r.value().warnings[1], "G9 is in the tracker's list only: left out");
  // Without names the order pairs them, and the counts must agree.
  std::vector<Fiducial> unnamed_ct, unnamed_field;
  for (const auto& p : ct) unnamed_ct.push_back({"", p}), unnamed_field.push_back({"", kTruth.apply(p)});
  EXPECT_TRUE(register_fiducials(unnamed_ct, unnamed_field).ok());
  unnamed_field.pop_back();
  EXPECT_EQ(register_fiducials(unnamed_ct, unnamed_field).error().message,
            "without unique names the fiducials pair by order, but the CT has 6 and the tracker 5");
}

TEST(PointRegistration, AMislocalisedFiducialAndAFarTargetAreNamed) {
  const auto ct = abdomen_fiducials();
  auto field = named(ct, kTruth);
  field[4].position_mm += Eigen::Vector3d(6, -3, 4);  // a marker that moved on the skin
  auto r = register_fiducials(named(ct), field, {{"tumour", {-40, -250, -130}}, {"far", {-40, -250, 400}}});
  ASSERT_TRUE(r.ok());
  const auto& w = r.value().warnings;
  EXPECT_TRUE(std::any_of(w.begin(), w.end(),
                          [](const std::string& s) { return s.rfind("F5 disagrees with the others", 0) == 0; }));
  EXPECT_TRUE(std::any_of(w.begin(), w.end(), [](const std::string& s) { return s.rfind("far is ", 0) == 0; }));
  EXPECT_FALSE(r.value().targets[0].outside);
  EXPECT_TRUE(r.value().targets[1].outside);
  EXPECT_GT(r.value().targets[1].predicted_tre_mm, r.value().targets[0].predicted_tre_mm);
}

TEST(PointRegistration, FreAndTreFollowFitzpatricksPredictionsWithinTenPercent) {
  const auto ct = abdomen_fiducials();
  const std::vector<Eigen::Vector3d> targets = {{-40, -250, -130}, {-40, -250, 0}, {150, -250, -130}};
  constexpr double kSigma = 0.5;  // per axis, on the tracker's side: FLE_rms = sqrt(3) 0.5 mm
  const double fle = std::sqrt(3.0) * kSigma, n = static_cast<double>(ct.size());
  std::mt19937 rng(17);
  std::normal_distribution<double> noise(0, kSigma);
  constexpr int kTrials = 4000;
  double fre2 = 0, fle_est2 = 0, loo2 = 0;
  std::vector<double> tre2(targets.size(), 0);
  for (int t = 0; t < kTrials; ++t) {
    auto field = named(ct, kTruth);
    for (auto& f : field) f.position_mm += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    auto r = register_fiducials(named(ct), field);
    ASSERT_TRUE(r.ok());
    fre2 += r.value().fre_rms_mm * r.value().fre_rms_mm;
    fle_est2 += r.value().fle_rms_mm * r.value().fle_rms_mm;
    for (double e : r.value().leave_one_out_mm) loo2 += e * e / n;
    for (std::size_t k = 0; k < targets.size(); ++k)
      tre2[k] += (r.value().T_field_ct.apply(targets[k]) - kTruth.apply(targets[k])).squaredNorm();
  }
  EXPECT_NEAR(std::sqrt(fre2 / kTrials), fle * std::sqrt(1 - 2 / n), 0.1 * fle * std::sqrt(1 - 2 / n));
  EXPECT_NEAR(std::sqrt(fle_est2 / kTrials), fle, 0.1 * fle);
  for (std::size_t k = 0; k < targets.size(); ++k) {
    const double predicted = predicted_tre_mm(ct, targets[k], fle), measured = std::sqrt(tre2[k] / kTrials);
    std::printf("target %zu: TRE %.3f mm measured, %.3f predicted\n", k, measured, predicted);
    EXPECT_NEAR(measured, predicted, 0.1 * predicted);
  }
  // A left-out fiducial's error is a TRE sample at a fiducial, plus that fiducial's own FLE.
  std::printf("leave-one-out RMS %.3f mm\n", std::sqrt(loo2 / kTrials));
  EXPECT_GT(std::sqrt(loo2 / kTrials), fle);
}

}  // namespace
}  // namespace lapnav::core::registration
