#pragma once
// The prior event-based detectors against the CNN on the same recordings (the paper's Table IV,
// docs/baselines.md), with the paper's protocol.
//
// Trajectories: in every event camera of every recording, the runs of consecutive visible truth
// labels (1 kHz; in the image, less than half hidden) between racket contacts, at least
// `min_trajectory_us` long. Each method is initialised once per trajectory at its first label
// (detect::runTrajectory): its detection rate is the share of trajectories whose initialisation
// succeeds, its errors and IoU count the labels of those trajectories it answers. Alberico et
// al. get the true position as the hint and their window placed at the truth (as in the paper).
// The CNN answers every label window (crop mode of eval::evaluateDetector: a crop around the
// truth plus the placement error); its detection rate is the share of labelled windows with an
// answer at confidence >= 0.1 within the match radius, as in the paper.
// Update rate: answers per second of processing on one thread (accept + generate, or the CNN's
// crop and forward pass).
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "rallies/detect/baselines.hpp"
#include "rallies/eval/detector_eval.hpp"

namespace rallies::eval {

struct BaselineEvalConfig {
  std::vector<std::string> methods = detect::baselineNames();
  detect::BaselineConfigs configs;
  TimeUs min_trajectory_us = 50000;
  TimeUs init_window_us = 5000;
  /// MethodResult::capped_error_px counts each label's error up to this, a miss as this.
  double error_cap_px = 20.0;
  DetectorEvalConfig cnn;  ///< crop size, placement error, threshold, match radius
};

struct MethodResult {
  std::string method;
  std::size_t trajectories = 0, initialised = 0;
  std::size_t labels = 0, answered = 0;
  MeanStd error_px, iou;
  double detection_rate = 0;
  double update_rate_hz = 0;
  /// Over every label of every trajectory (initialised or not): the centre error capped at
  /// error_cap_px, a label without an answer counting as the cap (the tuning objective).
  double capped_error_px = 0;
};

struct BaselineEvalResult {
  std::size_t trajectories = 0;
  std::size_t labels = 0;
  std::vector<MethodResult> methods;  ///< the baselines, then the CNN when given
  double wall_s = 0;
};

/// Evaluates the configured methods (and `cnn` when not null) on the recordings.
BaselineEvalResult evaluateBaselines(const std::vector<std::filesystem::path>& recordings,
                                     const BaselineEvalConfig& config, detect::Detector* cnn,
                                     const std::function<void(double)>& progress = {});

/// Tuning of the classical methods' parameters that the publications do not give, on a training
/// split: per method a few parameters, each over a short list of values, by coordinate descent
/// (each parameter in turn takes the value with the lowest objective, the others held; `passes`
/// rounds). Objective (lower is better): MethodResult::capped_error_px with the cap at
/// `miss_penalty_px`: the mean over every trajectory label of the centre error, an error above
/// the cap (a lock on a player) and a label without an answer (including every label of a
/// trajectory that fails to initialise) counting as the cap. So neither never answering nor
/// answering everywhere wins; tracking the ball on more labels does. EROS + Hough goes first: its
/// tuned values are also the median and particle filters' bootstrap. The CNN takes no part.
struct TuningParameter {
  std::string method;  ///< "median", "particle", "eros-hough", "alberico"
  std::string name;    ///< the YAML key path, e.g. "hough.min_z"
  std::vector<double> values;
};
/// The default search (docs/baselines.md, "Tuning").
std::vector<TuningParameter> defaultTuningGrid();

struct TuningConfig {
  std::vector<TuningParameter> grid = defaultTuningGrid();
  double miss_penalty_px = 20.0;
  int passes = 1;
};

struct TuningTrial {
  std::string method, name;
  double value = 0;
  double objective_px = 0;
  double detection_rate = 0;
  double error_px = 0;  ///< over answered labels
};

struct TuningResult {
  detect::BaselineConfigs configs;  ///< the tuned parameters (the rest as given)
  std::vector<TuningTrial> trials;  ///< every evaluation, in order
  /// Per method: the objective at the starting parameters and at the tuned ones.
  std::vector<std::pair<std::string, std::pair<double, double>>> objective_px;
  double wall_s = 0;
};

/// Tunes `start` (methods of `grid` only) on the recordings.
TuningResult tuneBaselines(const std::vector<std::filesystem::path>& recordings,
                           const BaselineEvalConfig& start, const TuningConfig& config,
                           const std::function<void(double)>& progress = {});

/// The methods that run on a binary 1 ms crop (median filter, particle filter, EROS + Hough) on
/// the real crops: the crop's active pixels become events spread over the last millisecond (in
/// a seeded random order) on a 64 x 64 sensor, and each method initialises itself as it does
/// without a hint (the Hough detection over the whole crop). A hint at the crop centre is no
/// help: the crops are centred on the previous label, about 9 px from the ball, beyond the
/// particle filter's spread.
struct RealCropsBaseline {
  std::string method;
  std::size_t crops = 0, answered = 0;
  double median_error_px = 0, mean_error_px = 0;
  LabelBias bias;  ///< answer minus label, over the answered crops (labelBias)
  /// By the image direction of the recordings' motion (realCropsByRecording, then
  /// realCropsByDirection: medians over recordings), as `rallies eval real-crops --by-recording`
  /// gives them for a model.
  std::vector<RealCropDirection> by_direction;
  /// Per crop, the answer's centre (none where the method gave no answer).
  std::vector<std::optional<Vec2>> answers_px;
};
/// The baselines that run on single crops: the trackers that start from one window (median,
/// particle, EROS + Hough; Alberico's needs a stream).
std::vector<std::string> cropBaselineNames();
/// `methods`: those of cropBaselineNames() to run, in their order there (empty: all of them);
/// Error for a name that is not one of them.
std::vector<RealCropsBaseline> baselinesOnRealCrops(const std::vector<io::EventCrop>& crops,
                                                    const detect::BaselineConfigs& configs = {},
                                                    std::uint64_t seed = 1,
                                                    const std::vector<std::string>& methods = {});

/// One estimator's centres for a set of crops (the labels may be one of them): none where it
/// gave no answer.
struct CropAnswers {
  std::string name;
  std::vector<std::optional<Vec2>> centre_px;
};
/// The median distance between two estimators' centres.
struct AnswerAgreement {
  std::string a, b;
  double median_distance_px = 0;
};
/// For every pair of `sets` (in order: (0, 1), (0, 2), ..., (1, 2), ...), the median distance
/// between their centres over the crops that every set answered, whose number is returned in
/// `common`. Throws Error if the sets differ in length.
std::vector<AnswerAgreement> answerAgreement(const std::vector<CropAnswers>& sets,
                                             std::size_t* common = nullptr);

}  // namespace rallies::eval
