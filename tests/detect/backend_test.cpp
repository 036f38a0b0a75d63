// The OpenCV DNN backend runs the same network as LibTorch: the Darknet description of the
// weights gives the same head outputs and the same detections, for a fresh network and for the
// shipped one (whose batch-norm statistics are not the identity).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/detect/model.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::detect {
namespace {

namespace fs = std::filesystem;

std::vector<float> sparseSurface(int batch, int channels, int h, int w, std::uint64_t seed) {
  // Like a surface of active events: mostly zeros, some pixels in (0, 1], a blob per input.
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> x(std::size_t(batch) * channels * h * w, 0.0f);
  for (auto& v : x) {
    if (u(rng) < 0.05f) v = u(rng);
  }
  for (int b = 0; b < batch; ++b) {
    const int cx = 20 + 30 * b, cy = 40;
    for (int c = 0; c < channels; ++c) {
      for (int y = cy - 6; y <= cy + 6; ++y) {
        for (int xx = cx - 6; xx <= cx + 6; ++xx) {
          if ((xx - cx) * (xx - cx) + (y - cy) * (y - cy) > 36) continue;
          x[((std::size_t(b) * channels + c) * h + y) * w + xx] = 0.5f + 0.5f * u(rng);
        }
      }
    }
  }
  return x;
}

void expectSameHeads(Detector& d, std::uint64_t seed) {
  const int batch = 2, h = 96, w = 128;
  const auto x = sparseSurface(batch, d.config().in_channels, h, w, seed);
  d.setBackend(Backend::LibTorch);
  const auto ref = d.forward(x, batch, h, w);
  d.setBackend(Backend::OpenCv);
  EXPECT_EQ(d.backend(), Backend::OpenCv);
  const auto got = d.forward(x, batch, h, w);
  for (int k = 0; k < kHeads; ++k) {
    ASSERT_EQ(got[std::size_t(k)].size(), ref[std::size_t(k)].size()) << "head " << k;
    double worst = 0, scale = 0;
    for (std::size_t i = 0; i < ref[std::size_t(k)].size(); ++i) {
      worst = std::max(worst, double(std::abs(got[std::size_t(k)][i] - ref[std::size_t(k)][i])));
      scale = std::max(scale, double(std::abs(ref[std::size_t(k)][i])));
    }
    EXPECT_GT(scale, 0.0);
    EXPECT_LT(worst, 1e-4 * std::max(1.0, scale)) << "head " << k;
  }
}

TEST(DetectorBackends, OpenCvMatchesLibTorchOnAFreshNetwork) {
  ModelConfig cfg;
  Detector d(cfg, 3);
  expectSameHeads(d, 1);
}

TEST(DetectorBackends, OpenCvMatchesLibTorchOnTheShippedModel) {
  Detector d(fs::path(RALLIES_SOURCE_DIR) / "models/ball_w025.pt");
  expectSameHeads(d, 2);
  // Same detections through the shared decoding.
  const int h = 96, w = 96;
  const auto x = sparseSurface(1, d.config().in_channels, h, w, 4);
  const Detector::Input in{x, 100, 200, 5000};
  d.setBackend(Backend::LibTorch);
  const auto a = d.detect({&in, 1}, h, w, 0.01);
  d.setBackend(Backend::OpenCv);
  const auto b = d.detect({&in, 1}, h, w, 0.01);
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(a[0].size(), b[0].size());
  for (std::size_t i = 0; i < a[0].size(); ++i) {
    EXPECT_NEAR(a[0][i].x_px, b[0][i].x_px, 1e-3);
    EXPECT_NEAR(a[0][i].y_px, b[0][i].y_px, 1e-3);
    EXPECT_NEAR(a[0][i].confidence, b[0][i].confidence, 1e-4);
  }
}

TEST(DetectorBackends, ExportWritesADarknetPair) {
  ModelConfig cfg;
  Detector d(cfg, 5);
  const test_support::TempDir tmp("darknet");
  const fs::path dir = tmp / "export";  // a folder that does not exist yet
  d.exportDarknet(dir / "ball.cfg", dir / "ball.weights");
  std::ifstream c(dir / "ball.cfg");
  const std::string text((std::istreambuf_iterator<char>(c)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("[net]"), std::string::npos);
  EXPECT_NE(text.find("groups=2"), std::string::npos);
  EXPECT_NE(text.find("[upsample]"), std::string::npos);
  // Weights: 20 header bytes, then per conv its floats (batch-norm layers add 3 vectors of
  // running statistics and scales beyond the parameters: beta and gamma are parameters).
  std::int64_t bn_extra = 0;
  {
    std::size_t pos = 0;
    while ((pos = text.find("batch_normalize=1\nfilters=", pos)) != std::string::npos) {
      pos += 26;
      bn_extra += 2 * std::stoll(text.substr(pos));
    }
  }
  EXPECT_EQ(std::int64_t(fs::file_size(dir / "ball.weights")),
            20 + 4 * (parameterCount(cfg) + bn_extra));
  EXPECT_THROW(parseBackend("tensorrt"), Error);
  EXPECT_EQ(parseBackend("opencv"), Backend::OpenCv);
  EXPECT_STREQ(toString(Backend::LibTorch), "libtorch");
}

}  // namespace
}  // namespace rallies::detect
