#include "lapnav/render/scene.hpp"

#include <string>

#include "lapnav/render/camera_projection.hpp"

namespace lapnav::render {

core::Result<SceneRenderer> SceneRenderer::create(const core::CameraModel& corrected, const SceneLayers& layers) {
  if (corrected.width == 0 || corrected.height == 0) return core::invalid("scene: the overlay's camera has no pixels");
  SceneRenderer scene;
  scene.camera_ = corrected;
  if (layers.video) {
    auto video = VideoLayer::create(layers.video->lens, corrected, layers.video->fourcc, layers.video->options);
    if (!video) return video.error();
    scene.video_.emplace(std::move(video.value()));
  }
  if (layers.volume) {
    if (layers.volume->volume == nullptr) return core::invalid("scene: the volume layer has no volume");
    auto volume = VolumeLayer::create(*layers.volume->volume, layers.volume->transfer, layers.volume->options);
    if (!volume) return volume.error();
    scene.volume_.emplace(std::move(volume.value()));
    const int spacing = layers.volume->ray_spacing_px;
    if (spacing < 1 || spacing > VolumeImage::max_spacing_px)
      return core::invalid("scene: the volume's rays must be 1 to " + std::to_string(VolumeImage::max_spacing_px) +
                           " pixels apart, not " + std::to_string(spacing));
    if (spacing != 1) {
      auto image = VolumeImage::create(corrected, spacing);
      if (!image) return image.error();
      scene.volume_image_.emplace(std::move(image.value()));
    }
  }
  if (!layers.labels.empty()) {
    auto labels = LabelLayer::create(layers.labels, corrected.width, corrected.height);
    if (!labels) return labels.error();
    scene.labels_.emplace(std::move(labels.value()));
  }
  if (layers.hud) {
    auto hud = HudLayer::create(*layers.hud, corrected.width, corrected.height);
    if (!hud) return hud.error();
    scene.hud_.emplace(std::move(hud.value()));
  }
  return scene;
}

core::Status SceneRenderer::upload(const camera::Frame& frame) {
  if (!video_) return core::invalid("scene: this scene has no video layer");
  return video_->upload(frame);
}

void SceneRenderer::draw(const std::optional<core::Pose>& T_camera_ct, const HudState& hud,
                         std::span<const ToolDrawing> tools) const {
  draw_layers(T_camera_ct);
  if (!hud_) return;
  if (T_camera_ct && show_tools_) draw_tools(*T_camera_ct, tools);
  shown_ = hud;
  shown_.overlay_shown = T_camera_ct.has_value();  // what was drawn, not what the caller thought
  hud_->draw(shown_);
}

void SceneRenderer::draw_no_video(const HudState& hud) const {
  glDisable(GL_BLEND);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  if (!hud_) return;
  shown_ = hud;
  shown_.overlay_shown = false;
  hud_->draw(shown_);
}

void SceneRenderer::draw_layers(const std::optional<core::Pose>& T_camera_ct) const {
  glDisable(GL_BLEND);
  glDepthMask(GL_TRUE);
  glClearDepthf(1);
  glClear(GL_DEPTH_BUFFER_BIT);  // far, until the volume says where it is opaque
  if (video_) {
    video_->draw();
  } else {
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
  }
  if (!T_camera_ct) return;
  if (volume_ && show_volume_) {
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);  // the ray caster's colour is premultiplied
    if (volume_image_)
      volume_image_->draw(*volume_, *T_camera_ct);
    else
      volume_->draw(camera_, *T_camera_ct);
    glDisable(GL_BLEND);
  }
  if (labels_ && show_labels_) labels_->draw(camera_, *T_camera_ct);
}

namespace {

// The part of segment a-b (camera frame) in front of the near plane, or none.
std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> in_front(Eigen::Vector3d a, Eigen::Vector3d b) {
  const double near = overlay_near_mm;
  if (a.z() < near && b.z() < near) return std::nullopt;
  if (a.z() < near) a += (near - a.z()) / (b.z() - a.z()) * (b - a);
  if (b.z() < near) b += (near - b.z()) / (a.z() - b.z()) * (a - b);
  return std::make_pair(a, b);
}

}  // namespace

void SceneRenderer::draw_tools(const core::Pose& T_camera_ct, std::span<const ToolDrawing> tools) const {
  // OpenCV's pixel (u, v) is centred at (u + 1/2, v + 1/2) of the HUD's plane, whose (0, 0) is the
  // image's top left corner.
  const auto pixel = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector2d(camera_.to_pixel(p.head<2>() / p.z()).array() + 0.5);
  };
  for (const ToolDrawing& tool : tools) {
    const Eigen::Vector3d tip = T_camera_ct.apply(tool.tip_mm);
    if (const auto shaft =
            in_front(tip, T_camera_ct.apply(tool.tip_mm + tool.shaft_mm * tool.shaft_direction.normalized())))
      hud_->draw_line(pixel(shaft->first), pixel(shaft->second), 4, {0.85f, 0.85f, 0.9f, 1});
    if (tool.nearest_mm)
      if (const auto gap = in_front(tip, T_camera_ct.apply(*tool.nearest_mm))) {
        hud_->draw_line(pixel(gap->first), pixel(gap->second), 2, {1, 0.9f, 0.2f, 1});
        hud_->draw_disc(pixel(gap->second), 3, {1, 0.9f, 0.2f, 1});
      }
    if (tip.z() >= 1) hud_->draw_disc(pixel(tip), 5, {0.2f, 1, 0.3f, 1});
  }
}

}  // namespace lapnav::render
