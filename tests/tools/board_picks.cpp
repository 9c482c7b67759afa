// board_picks: a test utility (not a tool) for the real-photo CLI test. Finds a chessboard's
// inner corners in a photo with OpenCV (cv::findChessboardCornersSB) and writes
//   DIR/NAME.pgm           the photo in gray (a frame image tileloc reads)
//   DIR/NAME-picks.jsonl   tilecalib picks of every other corner (a checkerboard of them)
//   DIR/NAME-all.jsonl     the same for every corner
// The board is taken to lie on the floor with its squares as the tiles: corner (i, j) at robot
// (x, y) = ((i + 2) s, (j - j0) s), x along the board direction that points most up the image
// (away from the camera), y to its left as seen from above, so that the robot stands at the
// world origin of a grid with its lines on the squares' edges.
//   board_picks IMAGE COLSxROWS SQUARE_M DIR NAME
// Exit 0 with the files written, 1 when the board is not found, 2 on bad arguments.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: board_picks IMAGE COLSxROWS SQUARE_M DIR NAME\n";
    return 2;
  }
  int cols = 0, rows = 0;
  if (std::sscanf(argv[2], "%dx%d", &cols, &rows) != 2 || cols < 3 || rows < 3) {
    std::cerr << "board_picks: bad pattern " << argv[2] << "\n";
    return 2;
  }
  const double s = std::atof(argv[3]);
  if (!(s > 0)) {
    std::cerr << "board_picks: bad square size " << argv[3] << "\n";
    return 2;
  }
  const std::string dir = argv[4], name = argv[5];
  const cv::Mat gray = cv::imread(argv[1], cv::IMREAD_GRAYSCALE);
  if (gray.empty()) {
    std::cerr << "board_picks: cannot read " << argv[1] << "\n";
    return 2;
  }
  std::vector<cv::Point2f> c;
  if (!cv::findChessboardCornersSB(gray, cv::Size(cols, rows), c, cv::CALIB_CB_ACCURACY | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    std::cerr << "board_picks: no " << cols << "x" << rows << " board in " << argv[1] << "\n";
    return 1;
  }
  // Board axes in the image: a along a row (column index), b across rows.
  auto at = [&](int i, int j) { return c[static_cast<size_t>(j) * cols + i]; };
  const cv::Point2f a = (at(cols - 1, 0) - at(0, 0)) / (cols - 1), b = (at(0, rows - 1) - at(0, 0)) / (rows - 1);
  // Forward (robot x): the one of +-a, +-b that points most up the image (most negative v).
  struct Axis {
    cv::Point2f d;
    bool along_a;
    int sign;
  };
  const Axis cand[4] = {{a, true, 1}, {-a, true, -1}, {b, false, 1}, {-b, false, -1}};
  Axis fwd = cand[0];
  for (const Axis& k : cand)
    if (k.d.y / std::hypot(k.d.x, k.d.y) < fwd.d.y / std::hypot(fwd.d.x, fwd.d.y)) fwd = k;
  // Left (robot y): the other board axis, signed so that (x, y) -> (u, v) has a negative
  // determinant, as a camera looking ahead at the floor sees it (u = -y, v = -x).
  const cv::Point2f other = fwd.along_a ? b : a;
  const float det = fwd.d.x * other.y - fwd.d.y * other.x;
  const int left_sign = det < 0 ? 1 : -1;
  const int nx = fwd.along_a ? cols : rows, ny = fwd.along_a ? rows : cols;
  const int j0 = (ny - 1) / 2;
  if (!cv::imwrite(dir + "/" + name + ".pgm", gray)) {
    std::cerr << "board_picks: cannot write " << dir << "/" << name << ".pgm\n";
    return 2;
  }
  std::ofstream picks(dir + "/" + name + "-picks.jsonl"), all(dir + "/" + name + "-all.jsonl");
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i) {
      // index along the forward axis and along the left axis
      const int ia = fwd.along_a ? i : j, ib = fwd.along_a ? j : i;
      const int nfa = fwd.along_a ? cols : rows, nfb = fwd.along_a ? rows : cols;
      const int kx = fwd.sign > 0 ? ia : nfa - 1 - ia;
      const int ky = left_sign > 0 ? ib : nfb - 1 - ib;
      const double x = (kx + 2) * s, y = (ky - j0) * s;
      const cv::Point2f p = at(i, j);
      char line[256];
      std::snprintf(line, sizeof line, "{\"version\":1,\"snapshot\":\"%s.pgm\",\"u\":%.3f,\"v\":%.3f,\"x\":%.6f,\"y\":%.6f}\n",
                    name.c_str(), p.x, p.y, x, y);
      all << line;
      if ((kx + ky) % 2 == 0) picks << line;
    }
  (void)nx;
  std::cout << "board " << cols << "x" << rows << " found: forward " << nx << " corners, left " << ny << "\n";
  return picks && all ? 0 : 2;
}
