#pragma once
// What the unit's loop gives its OpenIGTLink server (docs/openigtlink.md), in PLUS's
// names so that 3D Slicer and PLUS's tools know them:
//   the tracker thread  each filtered sample of the camera's sensor as LaparoscopeToTracker and of
//                       the instrument as InstrumentToTracker, at the sample's measurement time;
//                       once calibrated, CameraToTracker (the sensor's pose with the hand-eye
//                       calibration, eq. 4.16's chain) and CTToTracker (the registration) with
//                       them. A sample without a good pose (missing, out of volume, refused by the
//                       filter) and a link that went down stop a tool's TRANSFORMs and send its
//                       STATUS;
//   the render thread   the overlay's state, STRING OverlayState ("shown", or "hidden: why");
//   the camera thread   the frames, as IMAGE Video at the scene's rate, undistorted by the
//                       scene's lens unless it says otherwise;
//   on request          each shown label's mesh as POLYDATA of its name, in the CT's frame.
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "lapnav/appliance/scene_assets.hpp"
#include "lapnav/appliance/scene_config.hpp"
#include "lapnav/camera/frame_source.hpp"
#include "lapnav/core/pipeline/overlay_gate.hpp"
#include "lapnav/core/time/tool_tracking.hpp"
#include "lapnav/igtl/server.hpp"

namespace lapnav::appliance {

inline constexpr const char* kLaparoscopeTransform = "LaparoscopeToTracker";
inline constexpr const char* kInstrumentTransform = "InstrumentToTracker";
inline constexpr const char* kCameraTransform = "CameraToTracker";
inline constexpr const char* kCtTransform = "CTToTracker";
inline constexpr const char* kOverlayStateString = "OverlayState";

class IgtlFeed {
 public:
  // Starts the scene's server; `port`, when given, in place of the scene's.
  static core::Result<std::unique_ptr<IgtlFeed>> start(const SceneConfig& scene, const SceneAssets& assets,
                                                       std::optional<int> port, const hal::Clock& clock);
  igtl::Server& server() { return *server_; }

  void expect_video(const camera::Negotiated& mode);  // before the camera thread starts
  // The tracker thread: a sample of the camera's sensor or the instrument and its filter's update.
  void sample(bool is_camera, const core::ToolSample& s, const core::TrackingUpdate& update);
  void link(bool up, std::int64_t t_ns);                           // the tracker thread, after each poll
  void overlay(core::HideReason reason, std::int64_t t_ns);        // the render thread, each screen
  void frame(const camera::Frame& f) { server_->offer_frame(f); }  // the camera thread

 private:
  IgtlFeed(std::unique_ptr<igtl::Server> server, const SceneConfig& scene, const SceneAssets& assets);
  std::unique_ptr<igtl::Server> server_;
  const SceneConfig& scene_;
  const SceneAssets& assets_;
  bool hand_eye_known_, registration_known_;
  double image_depth_mm_;
  bool undistort_ = true;
  bool link_up_ = true;                     // the tracker thread's
  std::optional<core::HideReason> reason_;  // the render thread's
};

// `lapnav track --igtl-port`: a tracker alone, its samples unfiltered, each tool's as TRANSFORM
// <tool>ToTracker while it has a pose and its STATUS when that changes (`docs/openigtlink.md`).
class IgtlSampleFeed {
 public:
  explicit IgtlSampleFeed(igtl::Server& server) : server_(server) {}
  void sample(const core::ToolSample& s);
  void link(bool up, std::int64_t t_ns);  // after each poll

 private:
  igtl::Server& server_;
  std::vector<std::string> names_;  // the tools seen, for a link loss
  bool link_up_ = true;
};

}  // namespace lapnav::appliance
