#include "lapnav/record/tracker_messages.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>

#include "cdr.hpp"
#include "lapnav/io/pose_stream.hpp"
#include "lapnav/record/recording_info.hpp"

namespace lapnav::record {

namespace {

// geometry_msgs/msg/TransformStamped for one sample: header, child frame, translation and rotation.
void encode_transform(const core::ToolSample& s, cdr::Writer& w) {
  w.u32(1);  // one transform
  w.stamp(s.t_sample_ns);
  w.str(kFieldFrameId);
  w.str(s.tool_name());
  for (int i = 0; i < 3; ++i) w.f64(s.position_mm[i] / 1000.0);
  const Eigen::Quaterniond& q = s.orientation;
  w.f64(q.x());
  w.f64(q.y());
  w.f64(q.z());
  w.f64(q.w());
}

}  // namespace

const Schema& tool_sample_schema() {
  static const Schema s{
      "lapnav.ToolSample", "jsonschema",
      R"({"type":"object","properties":{"t_ns":{"type":"integer"},"tool":{"type":"string"},)"
      R"("status":{"type":"string"},"x_mm":{"type":["number","null"]},"y_mm":{"type":["number","null"]},)"
      R"("z_mm":{"type":["number","null"]},"qw":{"type":["number","null"]},"qx":{"type":["number","null"]},)"
      R"("qy":{"type":["number","null"]},"qz":{"type":["number","null"]},)"
      R"("quality":{"type":["number","null"]},"frame":{"type":"integer"}}})"};
  return s;
}

const Schema& tf_message_schema() {
  static const Schema s{"tf2_msgs/msg/TFMessage", "ros2msg",
                        "geometry_msgs/TransformStamped[] transforms\n"
                        "================================================================================\n"
                        "MSG: geometry_msgs/TransformStamped\n"
                        "std_msgs/Header header\n"
                        "string child_frame_id\n"
                        "Transform transform\n"
                        "================================================================================\n"
                        "MSG: geometry_msgs/Transform\n"
                        "Vector3 translation\n"
                        "Quaternion rotation\n"
                        "================================================================================\n"
                        "MSG: geometry_msgs/Vector3\n"
                        "float64 x\n"
                        "float64 y\n"
                        "float64 z\n"
                        "================================================================================\n"
                        "MSG: geometry_msgs/Quaternion\n"
                        "float64 x\n"
                        "float64 y\n"
                        "float64 z\n"
                        "float64 w\n" +
                            std::string(cdr::kHeaderDefinitions)};
  return s;
}

TrackerRecording::TrackerRecording(SessionRecorder& recorder)
    : recorder_(recorder), tf_(recorder.channel(kTransformTopic, tf_message_schema(), "cdr")) {}

void TrackerRecording::sample(const core::ToolSample& s) {
  Tool* tool = nullptr;
  for (std::size_t i = 0; i < tool_count_; ++i)
    if (std::strcmp(tools_[i].name.data(), s.tool.data()) == 0) tool = &tools_[i];
  if (!tool && tool_count_ < kMaxTools) {
    tool = &tools_[tool_count_++];
    tool->name = s.tool;
    tool->channel = recorder_.channel(std::string(kTrackerTopicPrefix) + s.tool.data(), tool_sample_schema(), "json");
  }
  if (!tool) return;
  std::array<char, 512> row;
  const std::size_t n = io::format_pose_row(s, io::PoseStreamFormat::jsonl, row);
  recorder_.record(tool->channel, s.device_frame, s.t_sample_ns, s.t_receive_ns,
                   std::span(reinterpret_cast<const std::uint8_t*>(row.data()), n));
  if (!s.has_pose()) return;
  cdr::Writer size;
  encode_transform(s, size);
  recorder_.record_with(tf_, tf_sequence_++, s.t_sample_ns, s.t_receive_ns, size.size(),
                        [&](std::span<std::uint8_t> out) {
                          cdr::Writer w(out);
                          encode_transform(s, w);
                        });
}

core::Result<core::ToolSample> sample_from_message(const io::McapChannel& c, const io::McapMessage& m) {
  const auto j = nlohmann::json::parse(m.data.begin(), m.data.end(), nullptr, false);
  const auto bad = [&] { return core::invalid(c.topic, "a sample that is not the pose stream's JSON line"); };
  if (!j.is_object() || !j.contains("status") || !j["status"].is_string() || !j.contains("tool")) return bad();
  core::ToolSample s;
  const auto status = core::tool_status_from_string(j["status"].get<std::string>());
  if (!status) return bad();
  s.status = *status;
  s.t_sample_ns = static_cast<std::int64_t>(m.log_time);
  s.t_receive_ns = static_cast<std::int64_t>(m.publish_time);
  s.device_frame = m.sequence;
  s.set_tool_name(j["tool"].get<std::string>());
  auto number = [&](const char* key, double& out) {
    if (!j.contains(key) || !j[key].is_number()) return false;
    out = j[key].get<double>();
    return true;
  };
  double v[7];
  s.has_position = number("x_mm", v[0]) && number("y_mm", v[1]) && number("z_mm", v[2]);
  s.has_orientation = number("qw", v[3]) && number("qx", v[4]) && number("qy", v[5]) && number("qz", v[6]);
  if (s.has_position) s.position_mm = {v[0], v[1], v[2]};
  if (s.has_orientation) s.orientation = Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
  double q = 0;
  if (number("quality", q)) s.quality = q;
  // As the pose stream's reader: finite numbers, a quaternion unit to the six printed decimals.
  if (!s.position_mm.allFinite() || !std::isfinite(q) ||
      (s.has_orientation && !(std::abs(s.orientation.norm() - 1) <= 1e-5)))
    return core::invalid(c.topic, "a sample whose pose is not finite or whose quaternion is not unit");
  return s;
}

}  // namespace lapnav::record
