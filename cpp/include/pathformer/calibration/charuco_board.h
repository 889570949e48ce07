// The calibration target: a ChArUco board (a chessboard whose white squares hold ArUco markers), and
// the pinhole camera model the board is seen through.
//
// Board frame: origin at the outer corner of the first square (the top-left of the drawn image),
// x along the squares_x direction, y along squares_y (down the drawn image), z into the board, so a
// camera looking at the printed face sees z pointing away from it. Corner k of the chessboard
// (k = 0 .. (squares_x - 1) * (squares_y - 1) - 1) is the inner corner OpenCV numbers k.
// Use an odd squares_y: OpenCV 4.6 lays out even-row boards differently from earlier and later
// versions, so a board printed by another tool would not match.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pathformer/common/status.h"

namespace cv {
namespace aruco {
class CharucoBoard;
class Dictionary;
}  // namespace aruco
}  // namespace cv

namespace pathformer {

struct BoardConfig {
  int squares_x = 7;                 // squares along the board x axis (columns of the drawn image)
  int squares_y = 5;                 // squares along y (rows); odd, see above
  double square_m = 0.04;            // chessboard square side, metres
  double marker_m = 0.03;            // ArUco marker side, metres (< square_m)
  std::string dictionary = "DICT_5X5_100";
};

// Pinhole intrinsics of an image of width x height pixels; pixel (0, 0) is the centre of the first
// pixel. distortion is OpenCV's (k1, k2, p1, p2, k3); zeros for a rectified stream.
struct PinholeCamera {
  int width = 0;
  int height = 0;
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  std::array<double, 5> distortion{};

  cv::Mat CameraMatrix() const;       // 3x3 CV_64F
  cv::Mat DistortionCoeffs() const;   // 1x5 CV_64F
};

// width, height >= 1; fx, fy > 0; all finite; principal point inside the image.
Status ValidateIntrinsics(const PinholeCamera& k);
// Names of the supported dictionaries: DICT_4X4_50 ... DICT_7X7_1000 and DICT_ARUCO_ORIGINAL.
Status DictionaryId(const std::string& name, int* id);

class CharucoTarget {
 public:
  // Validates the config (3 <= squares <= 40, 0 < marker < square, enough markers in the
  // dictionary) and builds the OpenCV board.
  static Status Create(const BoardConfig& cfg, CharucoTarget* out);

  const BoardConfig& config() const { return cfg_; }
  int num_corners() const { return (cfg_.squares_x - 1) * (cfg_.squares_y - 1); }
  // Inner corner k in the board frame (z = 0), metres.
  Eigen::Vector3d Corner(int k) const;
  // Board extent along x and y, metres.
  double width_m() const { return cfg_.squares_x * cfg_.square_m; }
  double height_m() const { return cfg_.squares_y * cfg_.square_m; }

  // The printable image: px_per_square pixels per square, margin_px white border on every side
  // (the board itself then spans [margin, margin + squares * px_per_square) in each axis).
  Status Draw(int px_per_square, int margin_px, cv::Mat* image_u8) const;

  const cv::Ptr<cv::aruco::CharucoBoard>& board() const { return board_; }
  const cv::Ptr<cv::aruco::Dictionary>& dictionary() const { return dictionary_; }

 private:
  BoardConfig cfg_;
  cv::Ptr<cv::aruco::CharucoBoard> board_;
  cv::Ptr<cv::aruco::Dictionary> dictionary_;
};

}  // namespace pathformer
