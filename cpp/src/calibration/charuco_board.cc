#include "pathformer/calibration/charuco_board.h"

#include <cmath>
#include <utility>

#include <opencv2/aruco/charuco.hpp>

namespace pathformer {
namespace {

struct NamedDictionary {
  const char* name;
  int id;
  int size;  // markers in the dictionary
};

constexpr NamedDictionary kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50, 50},       {"DICT_4X4_100", cv::aruco::DICT_4X4_100, 100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250, 250},    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000, 1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50, 50},       {"DICT_5X5_100", cv::aruco::DICT_5X5_100, 100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250, 250},    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000, 1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50, 50},       {"DICT_6X6_100", cv::aruco::DICT_6X6_100, 100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250, 250},    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000, 1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50, 50},       {"DICT_7X7_100", cv::aruco::DICT_7X7_100, 100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250, 250},    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000, 1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL, 1024},
};

const NamedDictionary* FindDictionary(const std::string& name) {
  for (const NamedDictionary& d : kDictionaries) {
    if (name == d.name) return &d;
  }
  return nullptr;
}

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

cv::Mat PinholeCamera::CameraMatrix() const {
  return (cv::Mat_<double>(3, 3) << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0);
}

cv::Mat PinholeCamera::DistortionCoeffs() const {
  cv::Mat d(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) d.at<double>(0, i) = distortion[i];
  return d;
}

Status ValidateIntrinsics(const PinholeCamera& k) {
  if (k.width < 1 || k.height < 1) {
    return InvalidArgument("intrinsics: image size " + std::to_string(k.width) + "x" +
                           std::to_string(k.height) + " must be at least 1x1");
  }
  if (!Finite(k.fx) || !Finite(k.fy) || k.fx <= 0.0 || k.fy <= 0.0) {
    return InvalidArgument("intrinsics: fx and fy must be finite and > 0");
  }
  if (!Finite(k.cx) || !Finite(k.cy) || k.cx < -0.5 || k.cy < -0.5 || k.cx > k.width - 0.5 ||
      k.cy > k.height - 0.5) {
    return InvalidArgument("intrinsics: the principal point (cx, cy) must be finite and inside the image");
  }
  for (double d : k.distortion) {
    if (!Finite(d)) return InvalidArgument("intrinsics: distortion coefficients must be finite");
  }
  return Status::Ok();
}

Status DictionaryId(const std::string& name, int* id) {
  const NamedDictionary* d = FindDictionary(name);
  if (d == nullptr) {
    return InvalidArgument("unknown ArUco dictionary '" + name + "' (e.g. DICT_5X5_100, DICT_4X4_50)");
  }
  *id = d->id;
  return Status::Ok();
}

Status CharucoTarget::Create(const BoardConfig& cfg, CharucoTarget* out) {
  if (out == nullptr) return InvalidArgument("CharucoTarget::Create: null output");
  if (cfg.squares_x < 3 || cfg.squares_y < 3 || cfg.squares_x > 40 || cfg.squares_y > 40) {
    return InvalidArgument("board: squares_x and squares_y must be in [3, 40]");
  }
  if (!Finite(cfg.square_m) || !Finite(cfg.marker_m) || cfg.square_m <= 0.0 || cfg.marker_m <= 0.0 ||
      cfg.marker_m >= cfg.square_m) {
    return InvalidArgument("board: need 0 < marker_m < square_m (finite, metres)");
  }
  const NamedDictionary* d = FindDictionary(cfg.dictionary);
  if (d == nullptr) {
    int unused = 0;
    return DictionaryId(cfg.dictionary, &unused);
  }
  const int markers = cfg.squares_x * cfg.squares_y / 2;  // markers sit on every other square
  if (markers > d->size) {
    return InvalidArgument("board: " + std::to_string(markers) + " markers do not fit the " +
                           std::to_string(d->size) + "-marker dictionary " + cfg.dictionary);
  }
  CharucoTarget t;
  t.cfg_ = cfg;
  t.dictionary_ = cv::aruco::getPredefinedDictionary(d->id);
  t.board_ = cv::aruco::CharucoBoard::create(cfg.squares_x, cfg.squares_y, static_cast<float>(cfg.square_m),
                                             static_cast<float>(cfg.marker_m), t.dictionary_);
  if (t.board_.empty() || static_cast<int>(t.board_->chessboardCorners.size()) != t.num_corners()) {
    return Internal("board: OpenCV built an unexpected ChArUco board");
  }
  *out = std::move(t);
  return Status::Ok();
}

Eigen::Vector3d CharucoTarget::Corner(int k) const {
  const cv::Point3f& p = board_->chessboardCorners[static_cast<std::size_t>(k)];
  return Eigen::Vector3d(p.x, p.y, p.z);
}

Status CharucoTarget::Draw(int px_per_square, int margin_px, cv::Mat* image_u8) const {
  if (image_u8 == nullptr) return InvalidArgument("CharucoTarget::Draw: null output");
  if (board_.empty()) return FailedPrecondition("CharucoTarget::Draw: board not created");
  if (px_per_square < 10 || px_per_square > 1000 || margin_px < 0 || margin_px > 10000) {
    return InvalidArgument("board image: px_per_square must be in [10, 1000], margin_px in [0, 10000]");
  }
  const cv::Size size(cfg_.squares_x * px_per_square + 2 * margin_px,
                      cfg_.squares_y * px_per_square + 2 * margin_px);
  board_->draw(size, *image_u8, margin_px, 1);
  return Status::Ok();
}

}  // namespace pathformer
