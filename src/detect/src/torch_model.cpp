// The network, its inference and its training: the only translation unit of rallies that
// includes LibTorch.
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <sstream>
#include <tuple>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "darknet_net.hpp"
#include "rallies/core/error.hpp"
#include "rallies/detect/model.hpp"
#include "rallies/io/zip_check.hpp"

namespace rallies::detect {
namespace fs = std::filesystem;
namespace F = torch::nn::functional;

namespace {

/// LibTorch's message without the C++ backtrace that what() appends: its first line, at most 200
/// characters.
std::string torchMessage(const c10::Error& e) {
  std::string why = e.what_without_backtrace();
  why = why.substr(0, std::min(why.find('\n'), std::size_t(200)));
  // LibTorch's plea for a better message is not ours to pass on.
  if (const auto plea = why.find(" (Could this error message be improved?");
      plea != std::string::npos)
    why.erase(plea);
  // A ZIP archive that LibTorch did not write.
  if (why.find("hasRecord(\"version\")") != std::string::npos)
    return "a ZIP archive, but not one LibTorch wrote: no version record";
  return why;
}

/// Throws Error when the loaded tensors (`loaded`, the network's after LibTorch's load) are not
/// those of the network the description gives (`fresh`: its names and shapes before the load): a
/// shape other than the description's, or less stored data than the shape needs (LibTorch's load
/// takes a stored tensor's shape and strides as they are).
void checkLoadedTensors(
    const torch::OrderedDict<std::string, torch::Tensor>& loaded,
    const std::vector<std::pair<std::string, std::vector<std::int64_t>>>& fresh) {
  for (const auto& [name, sizes] : fresh) {
    const torch::Tensor& t = loaded[name];
    if (t.sizes().vec() != sizes)
      throw Error(fmt::format(
          "its weights are not of the network its description gives: '{}' is {}, not {}", name,
          fmt::join(t.sizes().vec(), "x"), fmt::join(sizes, "x")));
    if (!t.is_contiguous())
      throw Error(fmt::format("its weight '{}' is not stored contiguously", name));
    const std::size_t need = std::size_t(t.storage_offset() + t.numel()) * t.element_size();
    if (!t.has_storage() || t.storage().nbytes() < need)
      throw Error(fmt::format("its weight '{}' holds {} bytes where its shape needs {}", name,
                              t.has_storage() ? t.storage().nbytes() : 0, need));
  }
}

std::vector<std::pair<std::string, std::vector<std::int64_t>>> shapesOf(
    const torch::OrderedDict<std::string, torch::Tensor>& tensors) {
  std::vector<std::pair<std::string, std::vector<std::int64_t>>> out;
  for (const auto& t : tensors) out.emplace_back(t.key(), t.value().sizes().vec());
  return out;
}

/// An error message without the "FILE: " it starts with, to be wrapped in another.
std::string withoutFilePrefix(std::string msg, const fs::path& file) {
  const std::string prefix = file.string() + ": ";
  if (msg.rfind(prefix, 0) == 0) msg.erase(0, prefix.size());
  return msg;
}

std::int64_t channels(double width, int n) {
  const auto c = std::int64_t(std::lround(n * width));
  return std::max<std::int64_t>(4, (c + 1) / 2 * 2);
}

struct ConvBnImpl : torch::nn::Module {
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d bn{nullptr};
  ConvBnImpl(std::int64_t in, std::int64_t out, std::int64_t k, std::int64_t stride = 1) {
    conv = register_module(
        "conv",
        torch::nn::Conv2d(
            torch::nn::Conv2dOptions(in, out, k).stride(stride).padding(k / 2).bias(false)));
    bn = register_module("bn", torch::nn::BatchNorm2d(out));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    return F::leaky_relu(bn(conv(x)), F::LeakyReLUFuncOptions().negative_slope(0.1));
  }
};
TORCH_MODULE(ConvBn);

/// CSPDarknet53-tiny block: returns (block output before pooling, fused features).
struct CspBlockImpl : torch::nn::Module {
  ConvBn a{nullptr}, b{nullptr}, c{nullptr}, fuse{nullptr};
  CspBlockImpl(std::int64_t in, std::int64_t ch) {
    a = register_module("a", ConvBn(in, ch, 3));
    b = register_module("b", ConvBn(ch / 2, ch / 2, 3));
    c = register_module("c", ConvBn(ch / 2, ch / 2, 3));
    fuse = register_module("fuse", ConvBn(ch, ch, 1));
  }
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x) {
    const torch::Tensor ya = a(x);
    const torch::Tensor half = ya.chunk(2, 1)[1];  // the second half, as darknet's group_id=1
    const torch::Tensor yb = b(half);
    const torch::Tensor yc = c(yb);
    const torch::Tensor f = fuse(torch::cat({yc, yb}, 1));
    return {torch::cat({ya, f}, 1), f};
  }
};
TORCH_MODULE(CspBlock);

struct BallNetImpl : torch::nn::Module {
  ConvBn c0{nullptr}, c1{nullptr};
  CspBlock b1{nullptr}, b2{nullptr}, b3{nullptr};
  ConvBn n1{nullptr}, n2{nullptr}, n3{nullptr}, u1{nullptr}, h8conv{nullptr};
  torch::nn::Conv2d out16{nullptr}, out8{nullptr};

  BallNetImpl(double w, int in_channels) {
    const auto C = [w](int n) { return channels(w, n); };
    const std::int64_t outs = kAnchorsPerHead * kOutputsPerAnchor;
    c0 = register_module("c0", ConvBn(in_channels, C(32), 3, 2));
    c1 = register_module("c1", ConvBn(C(32), C(64), 3, 2));
    b1 = register_module("b1", CspBlock(C(64), C(64)));
    b2 = register_module("b2", CspBlock(2 * C(64), C(128)));
    b3 = register_module("b3", CspBlock(2 * C(128), C(256)));
    n1 = register_module("n1", ConvBn(2 * C(256), C(512), 3));
    n2 = register_module("n2", ConvBn(C(512), C(256), 1));
    n3 = register_module("n3", ConvBn(C(256), C(512), 3));
    out16 = register_module(
        "out16", torch::nn::Conv2d(torch::nn::Conv2dOptions(C(512), outs, 1).bias(true)));
    u1 = register_module("u1", ConvBn(C(256), C(128), 1));
    h8conv = register_module("h8conv", ConvBn(C(128) + C(128), C(256), 3));
    out8 = register_module("out8",
                           torch::nn::Conv2d(torch::nn::Conv2dOptions(C(256), outs, 1).bias(true)));
    // Objectness bias at logit(0.01): few cells hold a ball.
    torch::NoGradGuard ng;
    for (auto* conv : {&out16, &out8}) {
      auto bias = (*conv)->bias.view({kAnchorsPerHead, kOutputsPerAnchor});
      bias.zero_();
      bias.select(1, 5).fill_(std::log(0.01 / 0.99));
    }
  }

  /// Returns {stride-8 head, stride-16 head}.
  std::array<torch::Tensor, 2> forward(const torch::Tensor& x) {
    torch::Tensor y = c1(c0(x));
    auto [y1, f1] = b1(y);
    (void)f1;
    auto [y2, f2] = b2(torch::max_pool2d(y1, 2, 2));
    auto [y3, f3] = b3(torch::max_pool2d(y2, 2, 2));
    (void)f3;
    const torch::Tensor t2 = n2(n1(y3));
    const torch::Tensor h16 = out16(n3(t2));
    const torch::Tensor up = F::interpolate(u1(t2), F::InterpolateFuncOptions()
                                                        .scale_factor(std::vector<double>{2.0, 2.0})
                                                        .mode(torch::kNearest));
    const torch::Tensor h8 = out8(h8conv(torch::cat({up, f2}, 1)));
    return {h8, h16};
  }
};
TORCH_MODULE(BallNet);

nlohmann::json configToJson(const ModelConfig& c) {
  nlohmann::json j;
  j["format"] = "rallies-ball-detector";
  j["version"] = 1;
  j["width"] = c.width;
  j["in_channels"] = c.in_channels;
  j["strides"] = c.heads.strides;
  j["radii_px"] = c.heads.radii_px;
  j["velocity_scale_px_per_ms"] = c.heads.velocity_scale_px_per_ms;
  j["anchor_ratio_max"] = c.heads.anchor_ratio_max;
  j["input"] = {{"channels", c.input.channels},
                {"width_px", c.input.width_px},
                {"height_px", c.input.height_px},
                {"window_us", c.input.window_us},
                {"decay", c.input.decay == repr::Decay::Linear ? "linear" : "exponential"}};
  return j;
}

ModelConfig configFromJson(const nlohmann::json& j) {
  if (j.value("format", "") != "rallies-ball-detector")
    throw Error("not a rallies ball-detector model");
  if (j.value("version", 0) != 1)
    throw Error("model description version " + j.value("version", nlohmann::json()).dump() +
                ", this build reads version 1");
  ModelConfig c;
  c.width = j.at("width").get<double>();
  c.in_channels = j.at("in_channels").get<int>();
  c.heads.strides = j.at("strides").get<std::array<int, kHeads>>();
  c.heads.radii_px =
      j.at("radii_px").get<std::array<std::array<double, kAnchorsPerHead>, kHeads>>();
  c.heads.velocity_scale_px_per_ms = j.at("velocity_scale_px_per_ms").get<double>();
  c.heads.anchor_ratio_max = j.at("anchor_ratio_max").get<double>();
  const auto& in = j.at("input");
  c.input.channels = in.at("channels").get<int>();
  c.input.width_px = in.at("width_px").get<int>();
  c.input.height_px = in.at("height_px").get<int>();
  c.input.window_us = in.at("window_us").get<TimeUs>();
  const std::string decay = in.at("decay").get<std::string>();
  if (decay != "linear" && decay != "exponential")
    throw Error("input decay '" + decay + "' is neither 'linear' nor 'exponential'");
  c.input.decay = decay == "linear" ? repr::Decay::Linear : repr::Decay::Exponential;
  return c;
}

void checkConfig(const ModelConfig& c) {
  if (!(c.width > 0 && c.width <= 4)) throw Error("model width must be in (0, 4]");
  if (c.in_channels != 1 && c.in_channels != 2) throw Error("model input channels must be 1 or 2");
  if (c.input.channels != c.in_channels)
    throw Error("model input spec has " + std::to_string(c.input.channels) +
                " channels, the network " + std::to_string(c.in_channels));
  if (c.heads.strides[0] != 8 || c.heads.strides[1] != 16)
    throw Error("the network's heads are at strides 8 and 16");
  for (const auto& head : c.heads.radii_px)
    if (!(head[0] > 0 && head[1] >= head[0] && head[1] < 1000))
      throw Error("anchor radii must be positive and increasing within a head");
  if (!(c.heads.velocity_scale_px_per_ms > 0 && c.heads.velocity_scale_px_per_ms < 1e4))
    throw Error("velocity_scale_px_per_ms must be positive");
  if (!(c.heads.anchor_ratio_max > 1 && c.heads.anchor_ratio_max < 1e3))
    throw Error("anchor_ratio_max must exceed 1");
  if (c.input.window_us <= 0 || c.input.window_us > 1'000'000)
    throw Error("input window_us must lie in (0, 1 s]");
  if (c.input.width_px <= 0 || c.input.height_px <= 0 || c.input.width_px > 8192 ||
      c.input.height_px > 8192)
    throw Error("input size must be positive");
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Darknet description of a BallNet (cfg text and weights bytes), layer for layer.

namespace {

constexpr double kOpenCvDarknetBnEps = 1e-6;

class DarknetWriter {
 public:
  DarknetWriter(int in_channels) {
    cfg_ << "[net]\nbatch=1\nwidth=" << 96 << "\nheight=" << 96 << "\nchannels=" << in_channels
         << "\n\n";
    // Header: major, minor, revision (int32), images seen (uint64 from version 0.2 on).
    const std::int32_t head[3] = {0, 2, 0};
    put(head, sizeof head);
    const std::uint64_t seen = 0;
    put(&seen, sizeof seen);
  }
  /// Adds a conv + batch norm + leaky layer; returns its index.
  int convBn(const ConvBnImpl& m) {
    const auto& w = m.conv->weight;
    cfg_ << "[convolutional]\nbatch_normalize=1\nfilters=" << w.size(0) << "\nsize=" << w.size(2)
         << "\nstride=" << m.conv->options.stride()->at(0) << "\npad=1\nactivation=leaky\n\n";
    // Darknet order: beta, gamma, running mean, running variance, then the weights.
    putTensor(m.bn->bias);
    putTensor(m.bn->weight);
    putTensor(m.bn->running_mean);
    // OpenCV's Darknet reader normalises with eps = 1e-6, LibTorch with the layer's eps (1e-5):
    // the difference goes into the variance, so that both divide by the same sqrt(var + eps).
    putTensor(m.bn->running_var + (m.bn->options.eps() - kOpenCvDarknetBnEps));
    putTensor(w);
    return layer_++;
  }
  int convLinear(const torch::nn::Conv2dImpl& c) {
    cfg_ << "[convolutional]\nfilters=" << c.weight.size(0) << "\nsize=" << c.weight.size(2)
         << "\nstride=1\npad=1\nactivation=linear\n\n";
    putTensor(c.bias);
    putTensor(c.weight);
    return layer_++;
  }
  int route(const std::vector<int>& layers, int groups = 1, int group_id = 0) {
    cfg_ << "[route]\nlayers=";
    for (std::size_t i = 0; i < layers.size(); ++i) cfg_ << (i ? "," : "") << layers[i];
    cfg_ << "\n";
    if (groups > 1) cfg_ << "groups=" << groups << "\ngroup_id=" << group_id << "\n";
    cfg_ << "\n";
    return layer_++;
  }
  int maxpool() {
    cfg_ << "[maxpool]\nsize=2\nstride=2\n\n";
    return layer_++;
  }
  int upsample() {
    cfg_ << "[upsample]\nstride=2\n\n";
    return layer_++;
  }
  /// A CSPDarknet53-tiny block; returns {block output, fused features} layer indices.
  std::pair<int, int> csp(const CspBlockImpl& b) {
    const int a = convBn(*b.a);
    route({a}, 2, 1);  // the second half of a's channels
    const int yb = convBn(*b.b);
    const int yc = convBn(*b.c);
    route({yc, yb});
    const int f = convBn(*b.fuse);
    const int out = route({a, f});
    return {out, f};
  }
  [[nodiscard]] std::string cfg() const { return cfg_.str(); }
  [[nodiscard]] const std::vector<char>& weights() const { return weights_; }

 private:
  void put(const void* p, std::size_t n) {
    const char* c = static_cast<const char*>(p);
    weights_.insert(weights_.end(), c, c + n);
  }
  void putTensor(const torch::Tensor& t) {
    const torch::Tensor c = t.detach().to(torch::kFloat32).contiguous();
    put(c.data_ptr<float>(), std::size_t(c.numel()) * sizeof(float));
  }
  std::ostringstream cfg_;
  std::vector<char> weights_;
  int layer_ = 0;
};

std::pair<std::string, std::vector<char>> darknetDescription(const BallNetImpl& n,
                                                             int in_channels) {
  DarknetWriter w(in_channels);
  w.convBn(*n.c0);
  w.convBn(*n.c1);
  const int y1 = w.csp(*n.b1).first;
  (void)y1;
  w.maxpool();
  const int f2 = w.csp(*n.b2).second;
  w.maxpool();
  w.csp(*n.b3);
  w.convBn(*n.n1);
  const int t2 = w.convBn(*n.n2);
  w.convBn(*n.n3);
  w.convLinear(*n.out16);
  w.route({t2});
  w.convBn(*n.u1);
  const int up = w.upsample();
  w.route({up, f2});
  w.convBn(*n.h8conv);
  w.convLinear(*n.out8);
  return {w.cfg(), w.weights()};
}

}  // namespace

struct Detector::Impl {
  ModelConfig config;
  BallNet net{nullptr};
  Backend backend = Backend::LibTorch;
  std::unique_ptr<internal::DarknetNet> darknet;
  bool flip_average = false;
  io::ZipCheck archive;  ///< of the file it was loaded from
};

const char* toString(Backend backend) {
  return backend == Backend::LibTorch ? "libtorch" : "opencv";
}

Backend parseBackend(const std::string& name) {
  if (name == "libtorch") return Backend::LibTorch;
  if (name == "opencv") return Backend::OpenCv;
  throw Error("unknown detector backend '" + name + "' (expected libtorch or opencv)");
}

int setOpenCvThreads(int threads) {
  return internal::setOpenCvThreads(threads);
}

void Detector::setBackend(Backend backend) {
  impl_->backend = backend;
  impl_->darknet.reset();
  if (backend == Backend::OpenCv) {
    const auto [cfg, weights] = darknetDescription(*impl_->net, impl_->config.in_channels);
    impl_->darknet =
        std::make_unique<internal::DarknetNet>(cfg, weights, impl_->config.in_channels);
  }
}

Backend Detector::backend() const {
  return impl_->backend;
}

void Detector::setFlipAveraging(bool on) {
  impl_->flip_average = on;
}

bool Detector::flipAveraging() const {
  return impl_->flip_average;
}

void Detector::exportDarknet(const fs::path& cfg_file, const fs::path& weights_file) const {
  const auto [cfg, weights] = darknetDescription(*impl_->net, impl_->config.in_channels);
  for (const auto& [path, data, size] :
       {std::tuple{cfg_file, cfg.data(), cfg.size()},
        std::tuple{weights_file, weights.data(), weights.size()}}) {
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    std::ofstream out(path, std::ios::binary);
    out.write(data, std::streamsize(size));
    if (!out) throw Error("cannot write '" + path.string() + "'");
  }
}

struct TrainAccess {
  static BallNet& net(Detector& d) { return d.impl_->net; }
};

Detector::Detector(const ModelConfig& config, std::uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  checkConfig(config);
  impl_->config = config;
  torch::manual_seed(seed);
  impl_->net = BallNet(config.width, config.in_channels);
  impl_->net->eval();
}

Detector::Detector(const fs::path& model_file) : impl_(std::make_unique<Impl>()) {
  if (!fs::exists(model_file)) throw Error(model_file.string() + ": model file not found");
  // LibTorch does not check the archive's CRC-32s: a damaged weight would load silently.
  try {
    impl_->archive = io::checkZipArchive(model_file);
  } catch (const Error& e) {
    throw Error(model_file.string() + ": not a readable rallies model (" +
                withoutFilePrefix(e.what(), model_file) + ")");
  }
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(model_file.string());
    torch::Tensor meta;
    // Its description first: an archive without one is another kind of file (an optimiser
    // state M.pt.optim, another program's model).
    if (!archive.try_read("rallies_meta", meta))
      throw Error(
          "not a rallies model: no 'rallies_meta' description in the archive (a training's "
          "optimiser state, .optim, or another program's model?)");
    const std::string text(static_cast<const char*>(meta.data_ptr()), std::size_t(meta.numel()));
    impl_->config = configFromJson(nlohmann::json::parse(text));
    checkConfig(impl_->config);
    impl_->net = BallNet(impl_->config.width, impl_->config.in_channels);
    const auto params = shapesOf(impl_->net->named_parameters());
    const auto buffers = shapesOf(impl_->net->named_buffers());
    impl_->net->load(archive);
    checkLoadedTensors(impl_->net->named_parameters(), params);
    checkLoadedTensors(impl_->net->named_buffers(), buffers);
  } catch (const Error& e) {
    throw Error(model_file.string() + ": " + e.what());
  } catch (const c10::Error& e) {
    throw Error(model_file.string() + ": not a readable rallies model (" + torchMessage(e) + ")");
  } catch (const std::exception& e) {
    throw Error(model_file.string() + ": cannot read the model (" +
                std::string(e.what()).substr(0, 200) + ")");
  }
  impl_->net->eval();
}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

const ModelConfig& Detector::config() const {
  return impl_->config;
}

const io::ZipCheck& Detector::archiveCheck() const {
  return impl_->archive;
}

Detector Detector::average(std::span<const fs::path> model_files) {
  if (model_files.empty()) throw Error("model averaging needs at least one model");
  Detector out(model_files.front());
  const std::string first = configToJson(out.impl_->config).dump();
  torch::NoGradGuard no_grad;
  auto sum_params = out.impl_->net->named_parameters();
  auto sum_buffers = out.impl_->net->named_buffers();
  for (std::size_t i = 1; i < model_files.size(); ++i) {
    const Detector other(model_files[i]);
    if (configToJson(other.impl_->config).dump() != first)
      throw Error(model_files[i].string() + ": another network or input than " +
                  model_files.front().string() + " (models to average must share them)");
    const auto params = other.impl_->net->named_parameters();
    for (auto& p : sum_params) p.value().add_(params[p.key()]);
    const auto buffers = other.impl_->net->named_buffers();
    for (auto& b : sum_buffers) {
      // Counters (batch norm's num_batches_tracked) keep the first model's value.
      if (b.value().is_floating_point()) b.value().add_(buffers[b.key()]);
    }
  }
  const double n = double(model_files.size());
  for (auto& p : sum_params) p.value().div_(n);
  for (auto& b : sum_buffers)
    if (b.value().is_floating_point()) b.value().div_(n);
  out.impl_->archive = {};  // no file holds the average yet
  return out;
}

void Detector::save(const fs::path& model_file) const {
  torch::serialize::OutputArchive archive;
  impl_->net->save(archive);
  const std::string text = configToJson(impl_->config).dump();
  torch::Tensor meta = torch::empty({std::int64_t(text.size())}, torch::kUInt8);
  std::memcpy(meta.data_ptr(), text.data(), text.size());
  archive.write("rallies_meta", meta);
  if (model_file.has_parent_path()) fs::create_directories(model_file.parent_path());
  const fs::path tmp = model_file.string() + ".tmp";
  archive.save_to(tmp.string());
  fs::rename(tmp, model_file);
}

std::int64_t parameterCount(const ModelConfig& config) {
  BallNet net(config.width, config.in_channels);
  std::int64_t n = 0;
  for (const auto& p : net->parameters()) n += p.numel();
  return n;
}

int setTorchThreads(int threads) {
  const int before = torch::get_num_threads();
  torch::set_num_threads(std::max(1, threads));
  return before;
}

std::array<std::vector<float>, kHeads> Detector::forward(std::span<const float> batch,
                                                         int batch_size, int height, int width) {
  const int m = impl_->config.heads.multiple();
  if (batch_size <= 0 || height <= 0 || width <= 0 || height % m != 0 || width % m != 0)
    throw Error("detector input " + std::to_string(width) + " x " + std::to_string(height) +
                ": must be positive multiples of " + std::to_string(m));
  const std::size_t n = std::size_t(batch_size) * impl_->config.in_channels * height * width;
  if (batch.size() != n)
    throw Error("detector input holds " + std::to_string(batch.size()) + " floats, expected " +
                std::to_string(n));
  if (impl_->backend == Backend::OpenCv)
    return impl_->darknet->forward(batch, batch_size, height, width);
  torch::NoGradGuard ng;
  impl_->net->eval();
  const torch::Tensor x =
      torch::from_blob(const_cast<float*>(batch.data()),
                       {batch_size, impl_->config.in_channels, height, width}, torch::kFloat32);
  const auto heads = impl_->net->forward(x);
  std::array<std::vector<float>, kHeads> out;
  for (int h = 0; h < kHeads; ++h) {
    const torch::Tensor t = heads[std::size_t(h)].contiguous();
    out[std::size_t(h)].assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
  }
  return out;
}

std::vector<std::vector<Detection>> Detector::detect(std::span<const Input> inputs, int height,
                                                     int width, double threshold, double nms_iou) {
  std::vector<std::vector<Detection>> out(inputs.size());
  if (inputs.empty()) return out;
  const std::size_t per = std::size_t(impl_->config.in_channels) * height * width;
  std::vector<float> batch(per * inputs.size());
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    if (inputs[i].data.size() != per)
      throw Error("detector input " + std::to_string(i) + " holds " +
                  std::to_string(inputs[i].data.size()) + " floats, expected " +
                  std::to_string(per));
    std::copy(inputs[i].data.begin(), inputs[i].data.end(),
              batch.begin() + std::ptrdiff_t(i * per));
  }
  const bool tta = impl_->flip_average;
  const std::size_t n = inputs.size();
  const int variants = tta ? 4 : 1;
  if (tta) {
    batch.resize(per * n * 4);
    const std::size_t plane = std::size_t(height) * width;
    for (int v = 1; v < 4; ++v) {
      const bool fx = v & 1, fy = v & 2;
      for (std::size_t i = 0; i < n; ++i) {
        const float* src = batch.data() + i * per;
        float* dst = batch.data() + (std::size_t(v) * n + i) * per;
        for (std::size_t c = 0; c < std::size_t(impl_->config.in_channels); ++c)
          for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x) {
              const int sx = fx ? width - 1 - x : x, sy = fy ? height - 1 - y : y;
              dst[c * plane + std::size_t(y) * width + x] =
                  src[c * plane + std::size_t(sy) * width + sx];
            }
      }
    }
  }
  const auto heads = forward(batch, int(n) * variants, height, width);
  const HeadLayout& L = impl_->config.heads;
  const auto decodeOne = [&](std::size_t b, const Input& in) {
    std::array<std::span<const float>, kHeads> mine;
    for (int h = 0; h < kHeads; ++h) {
      const std::size_t each = heads[std::size_t(h)].size() / (n * variants);
      mine[std::size_t(h)] = std::span<const float>(heads[std::size_t(h)]).subspan(b * each, each);
    }
    return suppressCircles(
        decodeHeads(mine, width, height, L, threshold, in.x0_px, in.y0_px, in.t_us), nms_iou);
  };
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = decodeOne(i, inputs[i]);
    if (!tta) continue;
    // Undo the flips. The surface models learned recording labels, projected centres where pixel
    // column c spans [c, c + 1) (so a mirrored crop maps x to width - x); the one-channel
    // real-crop models learned the real set's convention, pixel c at x = c (width - 1 - x).
    const double span = impl_->config.in_channels == 1 ? -1.0 : 0.0;
    std::array<std::vector<Detection>, 4> var;
    for (int v = 1; v < 4; ++v) {
      var[std::size_t(v)] = decodeOne(std::size_t(v) * n + i, inputs[i]);
      for (auto& d : var[std::size_t(v)]) {
        if (v & 1) {
          d.x_px = 2.0 * inputs[i].x0_px + width + span - d.x_px;
          d.vx_px_per_ms = -d.vx_px_per_ms;
        }
        if (v & 2) {
          d.y_px = 2.0 * inputs[i].y0_px + height + span - d.y_px;
          d.vy_px_per_ms = -d.vy_px_per_ms;
        }
      }
    }
    out[i] = averageFlipVariants(std::move(out[i]), std::span(var).subspan(1), nms_iou);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Training

double WeightSchedule::at(std::int64_t step) const {
  if (to_step <= from_step) return step >= from_step ? end : start;
  if (step <= from_step) return start;
  if (step >= to_step) return end;
  return start + (end - start) * double(step - from_step) / double(to_step - from_step);
}

namespace {

struct BatchTargets {
  std::array<torch::Tensor, kHeads> obj, pos, vmask, ox, oy, lr, vx, vy;
};

BatchTargets stackTargets(const std::vector<std::array<HeadTargets, kHeads>>& per) {
  BatchTargets bt;
  const auto B = std::int64_t(per.size());
  for (int h = 0; h < kHeads; ++h) {
    const auto& t0 = per[0][std::size_t(h)];
    const std::vector<std::int64_t> shape{B, kAnchorsPerHead, t0.rows, t0.cols};
    const auto stack = [&](std::vector<float> HeadTargets::*field) {
      torch::Tensor t = torch::empty(shape, torch::kFloat32);
      float* dst = t.data_ptr<float>();
      for (const auto& s : per) {
        const auto& v = s[std::size_t(h)].*field;
        dst = std::copy(v.begin(), v.end(), dst);
      }
      return t;
    };
    const auto hi = std::size_t(h);
    bt.obj[hi] = stack(&HeadTargets::objectness);
    bt.pos[hi] = stack(&HeadTargets::positive);
    bt.vmask[hi] = stack(&HeadTargets::velocity_mask);
    bt.ox[hi] = stack(&HeadTargets::offset_x);
    bt.oy[hi] = stack(&HeadTargets::offset_y);
    bt.lr[hi] = stack(&HeadTargets::log_radius);
    bt.vx[hi] = stack(&HeadTargets::velocity_x);
    bt.vy[hi] = stack(&HeadTargets::velocity_y);
  }
  return bt;
}

struct LossTensors {
  torch::Tensor obj, pos, rad, vel;
};

LossTensors computeLoss(const std::array<torch::Tensor, 2>& heads, const BatchTargets& t,
                        std::int64_t batch) {
  LossTensors L{torch::zeros({}), torch::zeros({}), torch::zeros({}), torch::zeros({})};
  for (int h = 0; h < kHeads; ++h) {
    const auto hi = std::size_t(h);
    const torch::Tensor& o = heads[hi];
    const torch::Tensor v =
        o.view({o.size(0), kAnchorsPerHead, kOutputsPerAnchor, o.size(2), o.size(3)});
    const torch::Tensor tx = v.select(2, 0), ty = v.select(2, 1), tr = v.select(2, 2);
    const torch::Tensor tvx = v.select(2, 3), tvy = v.select(2, 4), tobj = v.select(2, 5);
    L.obj = L.obj + F::binary_cross_entropy_with_logits(
                        tobj, t.obj[hi],
                        F::BinaryCrossEntropyWithLogitsFuncOptions().reduction(torch::kSum)) /
                        double(batch);
    const torch::Tensor np = t.pos[hi].sum().clamp_min(1.0);
    const torch::Tensor px = 2.0 * torch::sigmoid(tx) - 0.5;
    const torch::Tensor py = 2.0 * torch::sigmoid(ty) - 0.5;
    L.pos = L.pos + (t.pos[hi] * ((px - t.ox[hi]).square() + (py - t.oy[hi]).square())).sum() / np;
    L.rad = L.rad + (t.pos[hi] * (tr - t.lr[hi]).square()).sum() / np;
    const torch::Tensor nv = t.vmask[hi].sum().clamp_min(1.0);
    L.vel =
        L.vel + (t.vmask[hi] * ((tvx - t.vx[hi]).square() + (tvy - t.vy[hi]).square())).sum() / nv;
  }
  return L;
}

std::string rngState(const std::mt19937_64& rng) {
  std::ostringstream s;
  s << rng;
  return s.str();
}

}  // namespace

TrainResult train(Detector& model, SampleSource& source, const TrainConfig& config,
                  const std::function<void(const TrainProgress&)>& progress) {
  const ModelConfig& mc = model.config();
  if (!(source.spec() == mc.input))
    throw Error("training samples do not match the model's input (channels, size, window)");
  if (config.steps <= 0 || config.batch <= 0 || config.accumulation <= 0)
    throw Error("training: steps, batch and accumulation must be positive");
  setTorchThreads(config.threads);
  torch::manual_seed(config.seed);
  BallNet& net = TrainAccess::net(model);
  net->train();
  torch::optim::AdamW opt(net->parameters(), torch::optim::AdamWOptions(config.lr)
                                                 .betas({config.beta1, config.beta2})
                                                 .eps(config.eps)
                                                 .weight_decay(config.weight_decay));
  std::mt19937_64 rng(config.seed);
  TrainResult result;
  std::int64_t step = 0;
  const fs::path state_file = config.checkpoint.string() + ".state";
  const fs::path optim_file = config.checkpoint.string() + ".optim";
  // Copies the weights of the model in `file` into the network being trained.
  const auto load_weights = [&](const fs::path& file) {
    Detector loaded(file);
    torch::NoGradGuard ng;
    BallNet& src_net = TrainAccess::net(loaded);
    const auto src = src_net->named_parameters();
    const auto srcb = src_net->named_buffers();
    const auto same = [](const auto& dst, const auto& from) {
      if (dst.size() != from.size()) return false;
      for (const auto& p : dst)
        if (!from.contains(p.key()) || from[p.key()].sizes() != p.value().sizes()) return false;
      return true;
    };
    if (!same(net->named_parameters(), src) || !same(net->named_buffers(), srcb)) {
      const auto g = [](double v) {
        std::ostringstream os;
        os << v;  // 0.25, not 0.250000
        return os.str();
      };
      throw Error(file.string() + ": its network differs from the one being trained (width " +
                  g(loaded.config().width) + ", " + std::to_string(loaded.config().in_channels) +
                  " input channels, against " + g(mc.width) + ", " +
                  std::to_string(mc.in_channels) + ")");
    }
    for (auto& p : net->named_parameters()) p.value().copy_(src[p.key()]);
    for (auto& b : net->named_buffers()) b.value().copy_(srcb[b.key()]);
  };
  // A resume needs the whole checkpoint: the model and its training state (a missing optimiser
  // state restarts the optimiser). Without them it would train from scratch and overwrite the
  // model it was asked to continue.
  if (config.resume && !config.checkpoint.empty()) {
    if (!fs::exists(config.checkpoint))
      throw Error(config.checkpoint.string() +
                  ": nothing to resume (no checkpoint there); train without --resume");
    if (!fs::exists(state_file))
      throw Error(config.checkpoint.string() + " has no training state beside it (" +
                  state_file.filename().string() +
                  "): it cannot be resumed; fine-tune it with --init instead, or train again "
                  "without --resume (which overwrites it)");
  }
  if (config.resume && !config.checkpoint.empty()) {
    load_weights(config.checkpoint);
    if (fs::exists(optim_file)) {
      try {
        io::checkZipArchive(optim_file);
        torch::load(opt, optim_file.string());
        // The state of another network (another width or input) loads without complaint and
        // fails at the first step: each moment must have its parameter's shape.
        const auto& params = opt.param_groups().front().params();
        for (std::size_t k = 0; k < params.size(); ++k) {
          const torch::Tensor& p = params[k];
          const auto it = opt.state().find(c10::guts::to_string(p.unsafeGetTensorImpl()));
          if (it == opt.state().end()) continue;
          const auto& st = static_cast<const torch::optim::AdamWParamState&>(*it->second);
          if (st.exp_avg().sizes() != p.sizes() || st.exp_avg_sq().sizes() != p.sizes())
            throw Error(fmt::format(
                "the state of another network: parameter {} is {} in it, {} in the model", k,
                fmt::join(st.exp_avg().sizes().vec(), "x"), fmt::join(p.sizes().vec(), "x")));
        }
      } catch (const Error& e) {
        throw Error(optim_file.string() + ": cannot resume from this optimiser state (" +
                    withoutFilePrefix(e.what(), optim_file) +
                    "); delete it to restart the optimiser");
      } catch (const c10::Error& e) {
        throw Error(optim_file.string() + ": cannot resume from this optimiser state (" +
                    torchMessage(e) + "); delete it to restart the optimiser");
      }
    }
    std::ifstream in(state_file);
    std::string key;
    in >> key >> step;
    in >> rng;
    if (!in || key != "step" || step < 0)
      throw Error(state_file.string() + ": malformed training state");
    if (step > config.steps)
      throw Error(config.checkpoint.string() + ": the checkpoint is at step " +
                  std::to_string(step) + ", beyond the " + std::to_string(config.steps) +
                  " steps asked for");
  } else if (!config.init.empty()) {
    load_weights(config.init);
  }
  result.first_step = step;
  const InputSpec& spec = mc.input;
  const auto save_checkpoint = [&](std::int64_t s) {
    if (config.checkpoint.empty()) return;
    net->eval();
    model.save(config.checkpoint);
    torch::save(opt, optim_file.string());
    std::ofstream out(state_file.string() + ".tmp");
    out << "step " << s << "\n" << rngState(rng) << "\n";
    out.close();
    fs::rename(state_file.string() + ".tmp", state_file);
    net->train();
  };
  std::deque<LossTerms> recent;
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t first = step;
  while (step < config.steps) {
    const double wo = config.w_objectness.at(step), wp = config.w_position.at(step);
    const double wr = config.w_radius.at(step), wv = config.w_velocity.at(step);
    opt.zero_grad();
    LossTerms terms;
    for (int k = 0; k < config.accumulation; ++k) {
      std::vector<float> data(spec.size() * std::size_t(config.batch));
      std::vector<std::array<HeadTargets, kHeads>> targets;
      for (int b = 0; b < config.batch; ++b) {
        TrainingSample s = source.draw(rng);
        std::copy(s.input.begin(), s.input.end(), data.begin() + std::ptrdiff_t(b * spec.size()));
        targets.push_back(encodeTargets(s.balls, spec.width_px, spec.height_px, mc.heads));
      }
      const torch::Tensor x = torch::from_blob(
          data.data(), {config.batch, spec.channels, spec.height_px, spec.width_px},
          torch::kFloat32);
      const auto heads = net->forward(x);
      const LossTensors L = computeLoss(heads, stackTargets(targets), config.batch);
      const torch::Tensor total =
          (wo * L.obj + wp * L.pos + wr * L.rad + wv * L.vel) / double(config.accumulation);
      total.backward();
      const double a = 1.0 / config.accumulation;
      terms.objectness += a * L.obj.item<double>();
      terms.position += a * L.pos.item<double>();
      terms.radius += a * L.rad.item<double>();
      terms.velocity += a * L.vel.item<double>();
      terms.total += total.item<double>();
    }
    opt.step();
    ++step;
    recent.push_back(terms);
    if (recent.size() > 50) recent.pop_front();
    const auto meanOf = [](auto begin, auto end) {
      LossTerms m;
      const double n = double(std::distance(begin, end));
      for (auto it = begin; it != end; ++it) {
        m.total += it->total / n;
        m.objectness += it->objectness / n;
        m.position += it->position / n;
        m.radius += it->radius / n;
        m.velocity += it->velocity / n;
      }
      return m;
    };
    const LossTerms mean = meanOf(recent.begin(), recent.end());
    const std::int64_t done = step - first;
    const std::int64_t edge =
        std::max<std::int64_t>(1, std::min<std::int64_t>(10, (config.steps - first) / 2));
    if (done == edge) result.first_loss = meanOf(recent.end() - std::ptrdiff_t(edge), recent.end());
    result.loss_steps = std::min<std::int64_t>(edge, std::int64_t(recent.size()));
    result.last_loss = meanOf(
        recent.end() - std::ptrdiff_t(std::min<std::int64_t>(edge, std::int64_t(recent.size()))),
        recent.end());
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (progress) {
      TrainProgress p;
      p.step = step;
      p.steps = config.steps;
      p.loss = mean;
      p.elapsed_s = elapsed;
      p.eta_s = elapsed / double(step - first) * double(config.steps - step);
      progress(p);
    }
    if (config.checkpoint_every > 0 && step % config.checkpoint_every == 0 && step < config.steps)
      save_checkpoint(step);
    if (config.stop != nullptr && config.stop->load() && step < config.steps) {
      result.interrupted = true;
      break;
    }
  }
  if (step > first) save_checkpoint(step);  // (a resumed run already at its end changes nothing)
  net->eval();
  result.steps = step;
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace rallies::detect
