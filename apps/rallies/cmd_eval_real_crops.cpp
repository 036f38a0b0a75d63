// rallies eval real-crops: a model on the real event crops of a ball.
#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "model_loading.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/eval/crop_figure.hpp"
#include "rallies/eval/detector_eval.hpp"
#include "rallies/io/event_crops.hpp"

namespace rallies::cli {

namespace {

struct RealCropsArgs {
  bool flip_average = false;
  std::string backend = "opencv";
  std::string crops;
  std::string per_crop;
  std::string png;
  int png_crops = 12;
  std::string model;
  double threshold = 0.1;
  int threads = 2;
  bool by_recording = false;
  bool json = false;
};

nlohmann::json biasJson(const eval::LabelBias& b) {
  return {{"median_offset_px", {b.median_offset_px.x(), b.median_offset_px.y()}},
          {"median_along_px", b.median_along_px},
          {"median_across_px", b.median_across_px}};
}

// The crop set's name in a picture's title: its folder's (the set may be simulated, written by
// eval sim-vs-real --write-sim).
std::string cropSetName(const std::string& crops) {
  std::filesystem::path p(crops);
  if (!std::filesystem::is_directory(p)) p = p.parent_path();
  const std::string name = p.lexically_normal().filename().string();
  return name.empty() ? std::filesystem::absolute(p).lexically_normal().filename().string() : name;
}

// `a.png_crops` crops spread evenly over the set, each with its label and the model's answer.
void writeRealCropsFigure(const RealCropsArgs& a, const std::vector<io::EventCrop>& crops,
                          const eval::RealCropsResult& r) {
  const std::size_t n = std::min(crops.size(), std::size_t(a.png_crops));
  std::vector<io::EventCrop> picked;
  std::vector<eval::CropMark> marks;
  std::vector<std::string> captions;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = (2 * k + 1) * crops.size() / (2 * n);  // as eval sim-vs-real --png
    const auto& d = r.per_crop[i].answer;
    picked.push_back(crops[i]);
    const bool found = d.confidence > 0.0;  // a miss keeps confidence 0
    marks.push_back({found, Vec2(d.x_px, d.y_px), d.r_px});
    const double err = (Vec2(d.x_px, d.y_px) - crops[i].centre_px).norm();
    captions.push_back(found ? fmt::format("#{}: {:.1f} px", i, err)
                             : fmt::format("#{}: missed", i));
  }
  eval::CropFigureOptions o;
  o.scale = 4;
  eval::answerFigure(picked, marks, captions,
                     fmt::format("{} of the {} crops of {}; red: label (8 px disc), green: model",
                                 n, crops.size(), cropSetName(a.crops)),
                     6, o)
      .savePng(a.png);
}

void runRealCrops(const RealCropsArgs& a) {
  prepareOutputFile(a.png, "--png");
  prepareOutputFile(a.per_crop, "--per-crop");
  detect::Detector model = loadRealCropsModel(a.model, a.backend, a.threads, a.flip_average);
  const auto crops = io::readEventCrops(a.crops);
  const auto r = eval::evaluateRealCrops(model, crops, a.threshold);
  if (!a.per_crop.empty()) {
    std::ofstream out(a.per_crop);
    if (!out) throw Error(a.per_crop + ": cannot write");
    out << "index,label_x,label_y,x,y,r,vx,vy,confidence,centroid_x,centroid_y\n";
    for (std::size_t i = 0; i < crops.size(); ++i) {
      const auto& p = r.per_crop[i];
      // No answer (nothing at or above the threshold): its fields empty, not an answer at (0, 0).
      const bool answered = p.answer.confidence > 0 && p.answer.confidence >= a.threshold;
      const std::string answer =
          answered ? fmt::format("{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.4f}", p.answer.x_px,
                                 p.answer.y_px, p.answer.r_px, p.answer.vx_px_per_ms,
                                 p.answer.vy_px_per_ms, p.answer.confidence)
                   : std::string(",,,,,");
      out << fmt::format("{},{:.3f},{:.3f},{},{:.3f},{:.3f}\n", i, crops[i].centre_px.x(),
                         crops[i].centre_px.y(), answer, p.centroid_x_px, p.centroid_y_px);
    }
    out.close();
    if (!out) throw Error(a.per_crop + ": write failed");
  }
  if (!a.png.empty()) writeRealCropsFigure(a, crops, r);
  std::vector<eval::RealCropRecording> recs;
  eval::RealCropSpread within;
  if (a.by_recording) {
    recs = eval::realCropsByRecording(crops, r);
    within = eval::realCropsWithinRecordings(crops, r);
  }
  // Statistics over no crop are "-" (null in the JSON), not 0: the centroid's over the crops with
  // events, the answers' over those answered, the autocorrelation over at least three.
  std::size_t with_events = 0;
  for (const auto& c : crops) with_events += c.centroid().has_value();
  const auto num = [](double v, std::size_t n) {
    return n ? fmt::format("{:.2f}", v) : std::string("-");
  };
  const auto bias = [](const eval::LabelBias& b, std::size_t n) {
    return n ? biasJson(b) : nlohmann::json(nullptr);
  };
  if (a.json) {
    nlohmann::json rj = nlohmann::json::array();
    for (const auto& x : recs)
      rj.push_back(
          {{"first", x.first},
           {"crops", x.crops},
           {"detected", x.detected},
           {"median_step_px", {x.median_step_px.x(), x.median_step_px.y()}},
           {"median_error_px", jsonIf(x.detected > 0, x.median_error_px)},
           {"with_events", x.with_events},
           {"centroid_median_error_px", jsonIf(x.with_events > 0, x.centroid_median_error_px)},
           {"bias", bias(x.bias, x.detected)},
           {"centroid_bias", bias(x.centroid_bias, x.with_events)},
           // A cubic through 8 neighbours needs at least 9 crops.
           {"label_track_residual_px", jsonIf(x.crops >= 9, x.label_track_residual_px)}});
    nlohmann::json dj = nlohmann::json::array();
    for (const auto& g : eval::realCropsByDirection(recs))
      dj.push_back({{"direction", g.direction},
                    {"recordings", g.recordings},
                    {"crops", g.crops},
                    {"answered_recordings", g.answered_recordings},
                    {"median_error_px", jsonIf(g.answered_recordings > 0, g.median_error_px)},
                    {"recordings_with_events", g.recordings_with_events},
                    {"bias", bias(g.bias, g.answered_recordings)},
                    {"centroid_bias", bias(g.centroid_bias, g.recordings_with_events)}});
    emitJson(
        {{"model", a.model},
         {"backend", a.backend},
         {"flip_average", a.flip_average},
         {"recordings", rj},
         {"directions", dj},
         {"within_recordings",
          a.by_recording ? nlohmann::json{{"crops", within.crops},
                                          {"answer_label_px", within.answer_label_px},
                                          {"centroid_label_px", within.centroid_label_px},
                                          {"answer_centroid_px", within.answer_centroid_px},
                                          {"answer_label_lag1",
                                           jsonIf(within.crops >= 3, within.answer_label_lag1)}}
                         : nlohmann::json()},
         {"crops", r.crops},
         {"detected", r.detected},
         {"detection_rate", jsonIf(r.crops > 0, r.detectionRate())},
         {"median_error_px", jsonIf(r.detected > 0, r.median_error_px)},
         {"mean_error_px", jsonIf(r.detected > 0, r.mean_error_px)},
         {"centroid_median_error_px", jsonIf(with_events > 0, r.centroid_median_error_px)},
         {"centroid_mean_error_px", jsonIf(with_events > 0, r.centroid_mean_error_px)},
         {"median_radius_px", jsonIf(r.detected > 0, r.median_radius_px)},
         {"bias", bias(r.bias, r.detected)},
         {"centroid_bias", bias(r.centroid_bias, with_events)},
         {"target_median_error_px", 1.5}});
    return;
  }
  Table t({"", "median error (px)", "mean error (px)", "detection", "median offset x, y (px)",
           "along, across the motion (px)"});
  const auto pair = [](double u, double v) { return fmt::format("{:+.2f}, {:+.2f}", u, v); };
  const auto pairIf = [&pair](double u, double v, std::size_t n) {
    return n ? pair(u, v) : std::string("-");
  };
  t.row({"model", num(r.median_error_px, r.detected), num(r.mean_error_px, r.detected),
         fmt::format("{:.1f} %", 100 * r.detectionRate()),
         pairIf(r.bias.median_offset_px.x(), r.bias.median_offset_px.y(), r.detected),
         pairIf(r.bias.median_along_px, r.bias.median_across_px, r.detected)});
  t.row({"event centroid", num(r.centroid_median_error_px, with_events),
         num(r.centroid_mean_error_px, with_events), "-",
         pairIf(r.centroid_bias.median_offset_px.x(), r.centroid_bias.median_offset_px.y(),
                with_events),
         pairIf(r.centroid_bias.median_along_px, r.centroid_bias.median_across_px, with_events)});
  std::cout << fmt::format(
                   "{} crop{} of {}; target: median <= 1.5 px; offsets: answer minus label\n",
                   r.crops, r.crops == 1 ? "" : "s", cropSetName(a.crops))
            << t.str();
  if (!a.by_recording) return;
  Table rt({"first crop", "crops", "step per label (px)", "model error (px)", "model offset x, y",
            "along, across", "centroid offset x, y", "along, across", "label track (px)"});
  for (const auto& x : recs)
    rt.row({std::to_string(x.first), std::to_string(x.crops),
            pair(x.median_step_px.x(), x.median_step_px.y()), num(x.median_error_px, x.detected),
            pairIf(x.bias.median_offset_px.x(), x.bias.median_offset_px.y(), x.detected),
            // Along and across need the motion: two labels at least.
            pairIf(x.bias.median_along_px, x.bias.median_across_px, x.detected && x.crops >= 2),
            pairIf(x.centroid_bias.median_offset_px.x(), x.centroid_bias.median_offset_px.y(),
                   x.with_events),
            pairIf(x.centroid_bias.median_along_px, x.centroid_bias.median_across_px,
                   x.with_events && x.crops >= 2),
            num(x.label_track_residual_px, x.crops >= 9)});
  std::cout << fmt::format(
                   "\n{} recording{} (a recording starts at a label on the crop centre); medians "
                   "per recording; label track: how far each label lies from a cubic through its "
                   "8 neighbours\n",
                   recs.size(), recs.size() == 1 ? "" : "s")
            << rt.str();
  Table dt({"direction of motion", "recordings", "crops", "model error (px)", "model along, across",
            "centroid along, across"});
  for (const auto& g : eval::realCropsByDirection(recs))
    dt.row({g.direction, std::to_string(g.recordings), std::to_string(g.crops),
            num(g.median_error_px, g.answered_recordings),
            pairIf(g.bias.median_along_px, g.bias.median_across_px, g.answered_recordings),
            pairIf(g.centroid_bias.median_along_px, g.centroid_bias.median_across_px,
                   g.recordings_with_events)});
  std::cout << "\nby the image direction of the recording's motion (x right, y down; medians over "
               "recordings)\n"
            << dt.str();
  Table wt({"inside each recording, its median offset removed", "median distance (px)"});
  wt.row({"model answer from label", num(within.answer_label_px, within.crops)});
  wt.row({"event centroid from label", num(within.centroid_label_px, within.crops)});
  wt.row({"model answer from event centroid", num(within.answer_centroid_px, within.crops)});
  std::cout << fmt::format(
                   "\n{} crops with an answer and events; the answer-minus-label offset, its "
                   "recording's mean removed, has a lag-1 autocorrelation of {} over "
                   "consecutive crops (1: a smooth drift, 0: independent noise)\n",
                   within.crops,
                   within.crops >= 3 ? fmt::format("{:.2f}", within.answer_label_lag1) : "-")
            << wt.str();
}

}  // namespace

void addEvalRealCropsCommand(CLI::App& eval) {
  auto r = std::make_shared<RealCropsArgs>();
  auto* rc = eval.add_subcommand("real-crops", "A model on the real event crops of a ball");
  rc->add_option("--crops", r->crops, "Folder of the real crops (crops.bin, gt.csv)")
      ->required()
      ->check(CLI::ExistingDirectory);
  rc->add_option("--model", r->model, "Model trained with --sim-crops")->required();
  addThresholdOption(rc, r->threshold);
  addThreadsOption(rc, r->threads);
  addBackendOption(rc, r->backend);
  addFlipAverageOption(rc, r->flip_average);
  rc->add_option("--per-crop", r->per_crop, "Write each crop's answer and centroid to this CSV");
  auto* png_opt = rc->add_option("--png", r->png,
                                 "Picture of crops spread evenly over the set with their labels "
                                 "and the model's answers")
                      ->check(pngName());
  rc->add_option("--png-crops", r->png_crops, "Crops in the --png picture")
      ->check(CLI::Range(1, 60))
      ->needs(png_opt)
      ->capture_default_str();
  rc->add_flag("--by-recording", r->by_recording,
               "Also per recording of the set: motion, offsets of the answers and centroids, and "
               "how smooth the labels are as a track");
  rc->add_flag("--json", r->json, "Print JSON");
  rc->callback([r] { runRealCrops(*r); });
}

}  // namespace rallies::cli
