#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>

#include "rallies/core/error.hpp"
#include "rallies/detect/model.hpp"
#include "rallies/io/zip_check.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::detect {
namespace {
namespace fs = std::filesystem;

std::string slurpBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

ModelConfig tinyConfig() {
  ModelConfig c;
  c.width = 0.125;
  c.input.width_px = 32;
  c.input.height_px = 32;
  return c;
}

// Rings of events (ON on the leading half, OFF behind) at random places, radius 4-8 px; one
// sample in five is empty.
class RingSource final : public SampleSource {
 public:
  explicit RingSource(InputSpec spec) : spec_(spec) {}
  const InputSpec& spec() const override { return spec_; }
  TrainingSample draw(std::mt19937_64& rng) override {
    std::uniform_real_distribution<double> u(0, 1);
    TrainingSample s;
    s.input.assign(spec_.size(), 0.0F);
    if (u(rng) < 0.2) return s;
    const double x = 6 + u(rng) * 20, y = 6 + u(rng) * 20, r = 4 + 4 * u(rng);
    const double vx = 4 * u(rng) - 2;
    for (int k = 0; k < 64; ++k) {
      const double a = k * 2 * 3.14159265 / 64;
      const int px = int(std::lround(x + r * std::cos(a))),
                py = int(std::lround(y + r * std::sin(a)));
      if (px < 0 || py < 0 || px >= 32 || py >= 32) continue;
      const int ch = (std::cos(a) * vx > 0) ? 1 : 0;
      s.input[std::size_t((ch * 32 + py) * 32 + px)] = float(0.5 + 0.5 * u(rng));
    }
    s.balls.push_back({x, y, r, vx, 0.0, true});
    return s;
  }

 private:
  InputSpec spec_;
};

/// 60 steps of batch 8 at a high learning rate, velocity at full weight, no checkpoints.
TrainConfig shortRun() {
  TrainConfig tc;
  tc.steps = 60;
  tc.batch = 8;
  tc.accumulation = 1;
  tc.lr = 3e-3;
  tc.threads = 1;
  tc.checkpoint_every = 0;
  tc.w_velocity = {1.0, 1.0, 0, 0};
  return tc;
}

TEST(Model, ShortTrainingReducesTheLoss) {
  Detector net(tinyConfig(), 1);
  RingSource src(net.config().input);
  const TrainConfig tc = shortRun();
  std::vector<double> losses;
  const TrainResult r =
      train(net, src, tc, [&](const TrainProgress& p) { losses.push_back(p.loss.total); });
  std::cerr << "loss " << r.first_loss.total << " (obj " << r.first_loss.objectness << ") -> "
            << r.last_loss.total << " (obj " << r.last_loss.objectness << ", pos "
            << r.last_loss.position << ", vel " << r.last_loss.velocity << ")\n";
  EXPECT_EQ(r.steps, 60);
  ASSERT_EQ(losses.size(), 60U);
  EXPECT_LT(r.last_loss.total, 0.5 * r.first_loss.total);
  EXPECT_LT(r.last_loss.objectness, r.first_loss.objectness);
}

// Six steps of a tiny training, checkpointed at `checkpoint` every `every` steps.
TrainConfig sixSteps(const fs::path& checkpoint, std::int64_t every) {
  TrainConfig tc;
  tc.steps = 6;
  tc.batch = 4;
  tc.accumulation = 2;
  tc.threads = 1;
  tc.checkpoint_every = every;
  tc.checkpoint = checkpoint;
  return tc;
}

// The two networks answer a 32 x 32 input alike, head by head.
void expectSameAnswers(Detector& a, Detector& b) {
  std::vector<float> x(2 * 32 * 32, 0.0F);
  x[5 * 32 + 9] = 1.0F;
  x[1024 + 20 * 32 + 13] = 0.7F;
  const auto oa = a.forward(x, 1, 32, 32);
  const auto ob = b.forward(x, 1, 32, 32);
  for (int h = 0; h < kHeads; ++h) {
    ASSERT_EQ(oa[h].size(), ob[h].size());
    for (std::size_t i = 0; i < oa[h].size(); ++i) ASSERT_NEAR(oa[h][i], ob[h][i], 1e-5);
  }
}

TEST(Model, TrainingIsDeterministicAndResumes) {
  const test_support::TempDir tmp("detect_model");
  const fs::path& dir = tmp.path();
  TrainConfig tc = sixSteps(dir / "a.pt", 3);
  Detector a(tinyConfig(), 7);
  RingSource sa(a.config().input);
  const TrainResult ra = train(a, sa, tc);
  // The same run interrupted after 3 steps and resumed gives the same weights.
  TrainConfig half = tc;
  half.steps = 3;
  half.checkpoint = dir / "b.pt";
  Detector b(tinyConfig(), 7);
  RingSource sb(b.config().input);
  train(b, sb, half);
  TrainConfig rest = tc;
  rest.checkpoint = dir / "b.pt";
  rest.resume = true;
  Detector b2(tinyConfig(), 99);  // weights come from the checkpoint
  RingSource sb2(b2.config().input);
  const TrainResult rb = train(b2, sb2, rest);
  EXPECT_EQ(rb.first_step, 3);
  EXPECT_EQ(rb.steps, 6);
  expectSameAnswers(a, b2);
  EXPECT_GT(ra.wall_s, 0);
  // The optimiser state beside a checkpoint is no model, and is named as what it may be.
  try {
    const Detector wrong(dir / "a.pt.optim");
    ADD_FAILURE() << "an optimiser state read as a model";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no 'rallies_meta' description"), std::string::npos)
        << e.what();
  }
  // Resumed at its end: nothing trained, the checkpoint left alone.
  {
    Detector b4(tinyConfig(), 99);
    RingSource sb4(b4.config().input);
    const auto before = fs::last_write_time(dir / "b.pt");
    const TrainResult done = train(b4, sb4, rest);
    EXPECT_EQ(done.first_step, 6);
    EXPECT_EQ(done.steps, 6);
    EXPECT_EQ(fs::last_write_time(dir / "b.pt"), before);
    // Beyond the steps asked for, or without a complete checkpoint: errors, nothing overwritten.
    TrainConfig fewer = rest;
    fewer.steps = 4;
    EXPECT_THROW(train(b4, sb4, fewer), Error);
    TrainConfig none = rest;
    none.checkpoint = dir / "none.pt";
    EXPECT_THROW(train(b4, sb4, none), Error);
    EXPECT_FALSE(fs::exists(dir / "none.pt"));
    fs::copy_file(dir / "b.pt", dir / "c.pt");  // the weights without their training state
    TrainConfig bare = rest;
    bare.checkpoint = dir / "c.pt";
    try {
      train(b4, sb4, bare);
      ADD_FAILURE() << "resumed a model without its training state";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("has no training state beside it"), std::string::npos)
          << e.what();
    }
    EXPECT_EQ(fs::file_size(dir / "c.pt"), fs::file_size(dir / "b.pt"));
  }
  // The optimiser state of another network (another width) loads without complaint in LibTorch
  // and fails at the first step: it is named, with the way out, before any step.
  {
    ModelConfig wide = tinyConfig();
    wide.width = 0.25;
    Detector w(wide, 3);
    RingSource sw(w.config().input);
    TrainConfig one = sixSteps(dir / "w.pt", 0);
    one.steps = 1;
    train(w, sw, one);
    fs::copy_file(dir / "w.pt.optim", dir / "b.pt.optim", fs::copy_options::overwrite_existing);
    Detector b5(tinyConfig(), 99);
    RingSource sb5(b5.config().input);
    try {
      train(b5, sb5, rest);
      ADD_FAILURE() << "resumed from the optimiser state of another network";
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find((dir / "b.pt.optim").string() +
                         ": cannot resume from this optimiser state (the state of another "
                         "network: parameter 0 is "),
                std::string::npos)
          << msg;
      EXPECT_NE(msg.find("delete it"), std::string::npos) << msg;
    }
    fs::remove(dir / "b.pt.optim");  // a resume without it restarts the optimiser
  }
  // A negative step in the training state is no state.
  {
    const std::string state = slurpBytes(dir / "b.pt.state");
    std::ofstream(dir / "b.pt.state", std::ios::trunc) << "step -5\n"
                                                       << state.substr(state.find('\n') + 1);
    Detector b6(tinyConfig(), 99);
    RingSource sb6(b6.config().input);
    try {
      train(b6, sb6, rest);
      ADD_FAILURE() << "resumed from step -5";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("b.pt.state: malformed training state"),
                std::string::npos)
          << e.what();
    }
  }
  // A damaged optimiser state stops the resume with an error that names it and the way out.
  std::ofstream(dir / "b.pt.optim", std::ios::trunc) << "damaged";
  Detector b3(tinyConfig(), 99);
  RingSource sb3(b3.config().input);
  try {
    train(b3, sb3, rest);
    ADD_FAILURE() << "resumed from a damaged optimiser state";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find((dir / "b.pt.optim").string() + ": cannot resume"), std::string::npos)
        << msg;
    EXPECT_NE(msg.find("delete it"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

// A stop request (Ctrl-C in `rallies train`) ends the run after its step with a checkpoint there,
// and resuming it gives the weights of the run that was never stopped.
TEST(Model, AStoppedTrainingResumesToTheSameWeights) {
  const test_support::TempDir tmp("detect_model_stop");
  const fs::path& dir = tmp.path();
  const TrainConfig tc = sixSteps(dir / "a.pt", 0);  // only the stop's and the end's checkpoints
  Detector a(tinyConfig(), 7);
  RingSource sa(a.config().input);
  train(a, sa, tc);

  std::atomic<bool> stop{false};
  TrainConfig stopped = tc;
  stopped.checkpoint = dir / "b.pt";
  stopped.stop = &stop;
  Detector b(tinyConfig(), 7);
  RingSource sb(b.config().input);
  const TrainResult rs = train(b, sb, stopped, [&](const TrainProgress& p) {
    if (p.step == 2) stop.store(true);  // as a signal during the second step would
  });
  EXPECT_TRUE(rs.interrupted);
  EXPECT_EQ(rs.steps, 2);
  EXPECT_TRUE(fs::exists(dir / "b.pt.state"));
  stop.store(false);
  TrainConfig rest = stopped;
  rest.resume = true;
  Detector b2(tinyConfig(), 99);
  RingSource sb2(b2.config().input);
  const TrainResult rr = train(b2, sb2, rest);
  EXPECT_FALSE(rr.interrupted);
  EXPECT_EQ(rr.first_step, 2);
  expectSameAnswers(a, b2);
}

// Fine-tuning starts from the given model's weights: the same answers before any step, a lower
// first loss than from scratch, and a model of another width is refused.
TEST(Model, FineTuningStartsFromTheGivenWeights) {
  const test_support::TempDir tmp("detect_finetune");
  const fs::path& dir = tmp.path();
  TrainConfig tc = shortRun();
  tc.checkpoint = dir / "base.pt";
  Detector base(tinyConfig(), 5);
  RingSource src(base.config().input);
  const TrainResult scratch = train(base, src, tc);
  // A run of one step at a negligible learning rate keeps the starting weights (the batch-norm
  // running statistics still take one step of their momentum, so the answers move a little).
  TrainConfig ft = tc;
  ft.steps = 1;
  ft.lr = 1e-7;
  ft.checkpoint = dir / "ft.pt";
  ft.init = dir / "base.pt";
  Detector tuned(tinyConfig(), 99);  // its own initial weights are replaced
  std::vector<float> x(2 * 32 * 32, 0.0F);
  x[7 * 32 + 11] = 1.0F;
  x[1024 + 18 * 32 + 12] = 0.6F;
  const auto ob = base.forward(x, 1, 32, 32);
  const auto fresh = tuned.forward(x, 1, 32, 32);
  RingSource src2(tuned.config().input);
  const TrainResult rt = train(tuned, src2, ft);
  EXPECT_EQ(rt.first_step, 0);
  EXPECT_LT(rt.first_loss.total, 0.5 * scratch.first_loss.total);
  const auto ot = tuned.forward(x, 1, 32, 32);
  double before = 0, after = 0;  // largest difference from the base model's answers
  for (int h = 0; h < kHeads; ++h)
    for (std::size_t i = 0; i < ob[h].size(); ++i) {
      before = std::max(before, double(std::abs(ob[h][i] - fresh[h][i])));
      after = std::max(after, double(std::abs(ob[h][i] - ot[h][i])));
    }
  std::cerr << "largest difference from the base model: fresh " << before << ", fine-tuned "
            << after << "\n";
  EXPECT_GT(before, 0.1);
  EXPECT_LT(after, 0.1 * before);
  ModelConfig wider = tinyConfig();
  wider.width = 0.25;
  Detector other(wider, 1);
  RingSource src3(other.config().input);
  EXPECT_THROW(train(other, src3, ft), Error);
}

TEST(Model, SaveLoadRoundTripAndShapes) {
  const test_support::TempDir tmp("detect_roundtrip");
  const fs::path file = tmp / "model.pt";
  ModelConfig cfg = tinyConfig();
  cfg.heads.radii_px = {{{3.0, 6.0}, {11.0, 19.0}}};
  Detector a(cfg, 3);
  a.save(file);
  Detector b(file);
  // The loaded model keeps its archive's check: that of the file itself.
  const io::ZipCheck direct = io::checkZipArchive(file);
  EXPECT_GT(b.archiveCheck().entries, 10U);
  EXPECT_EQ(b.archiveCheck().entries, direct.entries);
  EXPECT_EQ(b.archiveCheck().content_id, direct.content_id);
  EXPECT_EQ(a.archiveCheck().entries, 0U);  // fresh weights: no file
  EXPECT_EQ(b.config().heads.radii_px, cfg.heads.radii_px);
  EXPECT_EQ(b.config().input, cfg.input);
  std::vector<float> x(2 * 2 * 48 * 64);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = float((i * 37) % 11) / 11.0F;
  const auto oa = a.forward(x, 2, 48, 64);
  const auto ob = b.forward(x, 2, 48, 64);
  EXPECT_EQ(oa[0].size(), 2U * 12 * 6 * 8);  // stride 8
  EXPECT_EQ(oa[1].size(), 2U * 12 * 3 * 4);  // stride 16
  EXPECT_EQ(oa, ob);
  EXPECT_THROW(a.forward(x, 2, 40, 64), Error);
  EXPECT_GT(parameterCount(cfg), 1000);
  EXPECT_GT(parameterCount(ModelConfig{}), 3 * parameterCount(cfg));  // about quadratic in width
}

std::uint32_t crc32Of(const char* data, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= std::uint8_t(data[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

/// Recomputes the CRC-32 of the stored ZIP entry holding byte `at` where readers take it: in its
/// central directory record, and in its local header where that gives one (an archive edited on
/// purpose, as another tool would write it).
void fixZipCrcAround(std::string& zip, std::size_t at) {
  const auto u16 = [&](std::size_t i) {
    return std::size_t(std::uint8_t(zip[i])) | (std::size_t(std::uint8_t(zip[i + 1])) << 8);
  };
  const auto u32 = [&](std::size_t i) { return u16(i) | (u16(i + 2) << 16); };
  const auto put32 = [&](std::size_t i, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) zip[i + std::size_t(k)] = char((v >> (8 * k)) & 0xFFu);
  };
  const std::size_t local = zip.rfind(std::string("PK\x03\x04"), at);
  ASSERT_NE(local, std::string::npos);
  const std::size_t data = local + 30 + u16(local + 26) + u16(local + 28);
  bool fixed = false;
  for (std::size_t c = zip.find("PK\x01\x02"); c != std::string::npos;
       c = zip.find("PK\x01\x02", c + 4)) {
    if (u32(c + 42) != local) continue;
    const std::size_t size = u32(c + 20);
    ASSERT_LT(at, data + size);
    const std::uint32_t crc = crc32Of(zip.data() + data, size);
    put32(c + 16, crc);
    if (u32(local + 14) != 0) put32(local + 14, crc);
    fixed = true;
  }
  ASSERT_TRUE(fixed);
}

TEST(Model, BadModelFileIsAnError) {
  EXPECT_THROW(Detector("/nonexistent/model.pt"), Error);
  const test_support::TempDir tmp("detect_bad");
  const fs::path file = tmp / "bad.pt";
  std::ofstream(file) << "not a model";
  try {
    Detector d{file};
    ADD_FAILURE() << "a text file loaded as a model";
  } catch (const Error& e) {
    // One line naming the file, without LibTorch's C++ backtrace.
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(file.string() + ": not a readable rallies model (", 0), 0u) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_EQ(msg.find("frame #"), std::string::npos) << msg;
  }
  // A flipped byte in a weight: LibTorch would load it; the archive's CRC-32 catches it.
  const fs::path good = tmp / "good.pt";
  Detector(tinyConfig(), 1).save(good);
  std::ifstream in(good, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t name = bytes.find("/data/0");
  const std::size_t header = bytes.rfind(std::string("PK\x03\x04"), name);
  ASSERT_NE(name, std::string::npos);
  ASSERT_NE(header, std::string::npos);
  const auto u16 = [&](std::size_t at) {
    return std::size_t(std::uint8_t(bytes[at])) | (std::size_t(std::uint8_t(bytes[at + 1])) << 8);
  };
  bytes[header + 30 + u16(header + 26) + u16(header + 28) + 2] ^= 0x40;
  const fs::path flipped = tmp / "flipped.pt";
  std::ofstream(flipped, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  EXPECT_NO_THROW(Detector{good});
  try {
    Detector d{flipped};
    ADD_FAILURE() << "a model with a damaged weight loaded";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_EQ(
        msg.rfind(flipped.string() + ": not a readable rallies model (damaged archive: entry '", 0),
        0u)
        << msg;
    EXPECT_NE(msg.find("fails its CRC-32 check"), std::string::npos) << msg;
  }
  // A description that disagrees with the weights (width 0.25 over the weights of 0.125), with
  // the archive's CRC-32s made right: LibTorch loads the weights as they are stored, whatever
  // shape the description gives.
  {
    std::string other = slurpBytes(good);
    const std::string from = "\"width\":0.125", to = "\"width\":0.250";
    const std::size_t at = other.find(from);
    ASSERT_NE(at, std::string::npos);
    other.replace(at, from.size(), to);
    fixZipCrcAround(other, at);
    const fs::path wider = tmp / "wider.pt";
    std::ofstream(wider, std::ios::binary).write(other.data(), std::streamsize(other.size()));
    try {
      Detector d{wider};
      ADD_FAILURE() << "a model loaded with weights of another network than its description's";
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind(wider.string() + ": its weights are not of the network its "
                                           "description gives: '",
                          0),
                0u)
          << msg;
    }
  }
  ModelConfig bad = tinyConfig();
  bad.in_channels = 3;
  EXPECT_THROW(Detector(bad, 1), Error);
  // A description no trained model has: radii out of order, a zero velocity scale.
  bad = tinyConfig();
  bad.heads.radii_px[0] = {9.0, 7.5};
  EXPECT_THROW(Detector(bad, 1), Error);
  bad = tinyConfig();
  bad.heads.velocity_scale_px_per_ms = 0;
  EXPECT_THROW(Detector(bad, 1), Error);
}

namespace {
// The weights of a model as floats, in the Darknet export's order (after its 20-byte header).
std::vector<float> exportedWeights(const Detector& d, const fs::path& stem) {
  const fs::path cfg = stem.string() + ".cfg", weights = stem.string() + ".weights";
  d.exportDarknet(cfg, weights);
  std::ifstream in(weights, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  fs::remove(cfg);
  fs::remove(weights);
  std::vector<float> w((bytes.size() - 20) / sizeof(float));
  std::memcpy(w.data(), bytes.data() + 20, w.size() * sizeof(float));
  return w;
}
}  // namespace

TEST(Model, AverageIsTheMeanOfTheWeights) {
  const test_support::TempDir tmp("detect_average");
  const fs::path& dir = tmp.path();
  const Detector a(tinyConfig(), 1), b(tinyConfig(), 2);
  a.save(dir / "a.pt");
  b.save(dir / "b.pt");
  const std::vector<fs::path> ab{dir / "a.pt", dir / "b.pt"};
  const Detector m = Detector::average(ab);
  const auto wa = exportedWeights(a, dir / "wa"), wb = exportedWeights(b, dir / "wb");
  const auto wm = exportedWeights(m, dir / "wm");
  ASSERT_EQ(wa.size(), wm.size());
  ASSERT_GT(wa.size(), 1000u);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < wa.size(); ++i) {
    EXPECT_NEAR(wm[i], 0.5F * (wa[i] + wb[i]), 1e-6F) << i;
    differ += wa[i] != wb[i];
  }
  EXPECT_GT(differ, wa.size() / 2);  // two seeds: the mean is neither model
  // Batch-norm statistics are averaged too: fresh models share theirs (mean 0, variance 1), so
  // take a trained model and a fresh one of its network.
  const fs::path shipped = fs::path(RALLIES_SOURCE_DIR) / "models/ball_w025.pt";
  const Detector trained(shipped);
  Detector(trained.config(), 5).save(dir / "fresh.pt");
  const std::vector<fs::path> tf{shipped, dir / "fresh.pt"};
  const auto wt = exportedWeights(trained, dir / "wt");
  const auto wf = exportedWeights(Detector(dir / "fresh.pt"), dir / "wf");
  const auto wtf = exportedWeights(Detector::average(tf), dir / "wtf");
  ASSERT_EQ(wt.size(), wtf.size());
  for (std::size_t i = 0; i < wt.size(); ++i)
    ASSERT_NEAR(wtf[i], 0.5F * (wt[i] + wf[i]), 1e-5F * (1.0F + std::abs(wt[i]))) << i;
  // A model averaged with itself is itself.
  const std::vector<fs::path> aa{dir / "a.pt", dir / "a.pt"};  // (a + a) / 2 = a exactly
  EXPECT_EQ(exportedWeights(Detector::average(aa), dir / "waa"), wa);
  EXPECT_EQ(Detector::average(aa).archiveCheck().content_id, 0U);  // not the first file's
  // Models of another network are refused, naming the file.
  ModelConfig wide = tinyConfig();
  wide.width *= 2;
  Detector(wide, 1).save(dir / "wide.pt");
  const std::vector<fs::path> mixed{dir / "a.pt", dir / "wide.pt"};
  try {
    (void)Detector::average(mixed);
    ADD_FAILURE() << "models of two widths averaged";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("wide.pt"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)Detector::average(std::span<const fs::path>{}), Error);
}

TEST(WeightSchedule, InterpolatesLinearly) {
  const WeightSchedule w{0.0, 2.0, 100, 300};
  EXPECT_DOUBLE_EQ(w.at(0), 0.0);
  EXPECT_DOUBLE_EQ(w.at(200), 1.0);
  EXPECT_DOUBLE_EQ(w.at(400), 2.0);
}

}  // namespace
}  // namespace rallies::detect
