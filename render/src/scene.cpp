#include "lapnav/render/scene.hpp"

namespace lapnav::render {

core::Result<SceneRenderer> SceneRenderer::create(const core::CameraModel& corrected, const SceneLayers& layers) {
  if (corrected.width == 0 || corrected.height == 0) return core::Error{core::ErrorKind::invalid_argument, "scene: the overlay's camera has no pixels"};
  SceneRenderer scene;
  scene.camera_ = corrected;
  if (layers.video) {
    auto video = VideoLayer::create(layers.video->lens, corrected, layers.video->fourcc, layers.video->options);
    if (!video) return video.error();
    scene.video_.emplace(std::move(video.value()));
  }
  if (layers.volume) {
    if (layers.volume->volume == nullptr) return core::Error{core::ErrorKind::invalid_argument, "scene: the volume layer has no volume"};
    auto volume = VolumeLayer::create(*layers.volume->volume, layers.volume->transfer, layers.volume->options);
    if (!volume) return volume.error();
    scene.volume_.emplace(std::move(volume.value()));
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
  if (!video_) return core::Error{core::ErrorKind::invalid_argument, "scene: this scene has no video layer"};
  return video_->upload(frame);
}

void SceneRenderer::draw(const std::optional<core::Pose>& T_camera_ct, const HudState& hud) const {
  draw_layers(T_camera_ct);
  if (!hud_) return;
  HudState shown = hud;
  shown.overlay_shown = T_camera_ct.has_value();  // what was drawn, not what the caller thought
  hud_->draw(shown);
}

void SceneRenderer::draw_layers(const std::optional<core::Pose>& T_camera_ct) const {
  glDisable(GL_BLEND);
  if (video_) {
    video_->draw();
  } else {
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
  }
  if (!T_camera_ct) return;
  if (volume_) {
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);  // the ray caster's colour is premultiplied
    volume_->draw(camera_, *T_camera_ct);
    glDisable(GL_BLEND);
  }
  if (labels_) labels_->draw(camera_, *T_camera_ct);
}

}  // namespace lapnav::render
