#include "darknet_net.hpp"

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>

#include "rallies/core/error.hpp"

namespace rallies::detect::internal {

struct DarknetNet::Impl {
  cv::dnn::Net net;
  std::vector<std::string> outputs;
  int in_channels = 2;
};

DarknetNet::DarknetNet(const std::string& cfg, const std::vector<char>& weights, int in_channels)
    : impl_(std::make_unique<Impl>()) {
  try {
    impl_->net =
        cv::dnn::readNetFromDarknet(cfg.data(), cfg.size(), weights.data(), weights.size());
  } catch (const cv::Exception& e) {
    throw Error("OpenCV cannot read the network's Darknet description: " + std::string(e.what()));
  }
  if (impl_->net.empty()) throw Error("OpenCV read an empty network");
  impl_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  impl_->outputs = impl_->net.getUnconnectedOutLayersNames();
  if (impl_->outputs.size() != std::size_t(kHeads))
    throw Error("the Darknet network has " + std::to_string(impl_->outputs.size()) +
                " outputs, expected " + std::to_string(kHeads));
  impl_->in_channels = in_channels;
}

DarknetNet::~DarknetNet() = default;

std::array<std::vector<float>, kHeads> DarknetNet::forward(std::span<const float> batch,
                                                           int batch_size, int height, int width) {
  const int dims[4] = {batch_size, impl_->in_channels, height, width};
  // OpenCV only reads the blob; the Mat header wraps the caller's data without a copy.
  const cv::Mat blob(4, dims, CV_32F, const_cast<float*>(batch.data()));
  impl_->net.setInput(blob);
  std::vector<cv::Mat> outs;
  impl_->net.forward(outs, impl_->outputs);
  std::array<std::vector<float>, kHeads> heads;
  for (const cv::Mat& m : outs) {
    if (m.dims != 4 || m.type() != CV_32F) throw Error("unexpected Darknet output shape");
    // The stride-8 head has twice the rows of the stride-16 one.
    const int h = m.size[2] * 8 == height ? 0 : 1;
    const cv::Mat c = m.isContinuous() ? m : m.clone();
    heads[std::size_t(h)].assign(c.ptr<float>(), c.ptr<float>() + c.total());
  }
  if (heads[0].empty() || heads[1].empty()) throw Error("the Darknet outputs are not the heads");
  return heads;
}

int setOpenCvThreads(int threads) {
  const int before = cv::getNumThreads();
  cv::setNumThreads(std::max(1, threads));
  return before;
}

}  // namespace rallies::detect::internal
