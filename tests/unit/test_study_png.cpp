// The report's figures as cairo draws them: the canvas's primitives land in the PNG where the SVG
// puts them, read back from the written file with OpenCV's decoder (not the writer's); the SVG
// document is the same bytes each time.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "reach/core/errors.hpp"
#include "reach/study/svg.hpp"
#include "test_util.hpp"

namespace {

using reach::study::svg::Canvas;
using reach::study::svg::write_png;

bool dark(const cv::Mat& img, int x, int y) {
  const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
  return p[0] < 128 && p[1] < 128 && p[2] < 128;
}
int dark_in(const cv::Mat& img, cv::Rect r) {
  r &= cv::Rect(0, 0, img.cols, img.rows);
  int n = 0;
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) n += dark(img, x, y);
  return n;
}

TEST(StudyPng, PrimitivesLandWhereTheSvgPutsThem) {
  reach::testing::TempDir dir("reach_png");
  Canvas c(100, 60);
  c.rect(10, 10, 20, 10, "#ff0000");
  c.circle(70, 20, 5, "#00ff00");
  c.line(0, 50, 100, 50, "#000", 1, "4,4");
  c.text(50, 40, "Hi", 10, "middle");
  c.text(8, 30, "label", 10, "middle", -90);
  const std::string path = (dir / "f.png").string();
  write_png(c, path, 2.0);
  const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 200);
  ASSERT_EQ(img.rows, 120);
  EXPECT_EQ(img.at<cv::Vec3b>(30, 40), cv::Vec3b(0, 0, 255));   // inside the red rectangle (BGR)
  EXPECT_EQ(img.at<cv::Vec3b>(10, 10), cv::Vec3b(255, 255, 255));
  EXPECT_EQ(img.at<cv::Vec3b>(40, 140), cv::Vec3b(0, 255, 0));  // the circle's centre
  // Dashes of 4 canvas px on, 4 off: at scale 2, x 0–7 drawn, 8–15 not.
  EXPECT_TRUE(dark(img, 4, 100));
  EXPECT_FALSE(dark(img, 12, 100));
  EXPECT_TRUE(dark(img, 20, 100));
  // "Hi" centred on x = 50 above its baseline y = 40; nothing of it far to the sides.
  EXPECT_GT(dark_in(img, {88, 66, 24, 14}), 10);
  EXPECT_EQ(dark_in(img, {20, 60, 50, 20}) + dark_in(img, {140, 60, 60, 20}), 0);  // (the label is left of x = 16)
  // The −90° label runs upwards along x = 8 with its glyphs to the left of it, centred on y = 30.
  EXPECT_GT(dark_in(img, {0, 40, 16, 40}), 20);
  EXPECT_EQ(dark_in(img, {20, 30, 20, 60}), 0);
}

// "_{…}" sets a subscript: smaller glyphs below the baseline, where "vcons" has no ink, and no
// braces (the subscripted text ends before the plain one does).
TEST(StudyPng, SubscriptMarkup_DropsBelowTheBaseline) {
  reach::testing::TempDir dir("reach_png");
  Canvas sub(120, 40), plain(120, 40);
  sub.text(10, 30, "v_{cons}", 20, "start");
  plain.text(10, 30, "vcons", 20, "start");
  write_png(sub, (dir / "sub.png").string(), 2.0);
  write_png(plain, (dir / "plain.png").string(), 2.0);
  const cv::Mat a = cv::imread((dir / "sub.png").string(), cv::IMREAD_COLOR);
  const cv::Mat b = cv::imread((dir / "plain.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(a.cols, 240);
  ASSERT_EQ(b.rows, 80);
  EXPECT_GT(dark_in(a, {20, 0, 220, 60}), 50);    // both are drawn
  EXPECT_GT(dark_in(b, {20, 0, 220, 60}), 50);
  EXPECT_GT(dark_in(a, {20, 63, 220, 8}), 10);    // baseline at y = 60 px
  EXPECT_EQ(dark_in(b, {20, 63, 220, 8}), 0);
  EXPECT_EQ(dark_in(a, {115, 0, 125, 80}), 0);
  EXPECT_GT(dark_in(b, {115, 0, 125, 80}), 10);
}

TEST(StudyPng, SvgDocument_IsTheSameBytesEachTime) {
  Canvas c(100, 60);
  c.rect(10, 10, 20, 10, "#ff0000");
  c.text(50, 40, "ρ σ α d_{m}", 10);
  const std::string a = c.str();
  EXPECT_EQ(a, c.str());
  EXPECT_NE(a.find("<svg"), std::string::npos);
  EXPECT_NE(a.find("width=\"100\" height=\"60\" viewBox=\"0 0 100 60\""), std::string::npos) << a.substr(0, 300);
  EXPECT_NE(a.find("<symbol"), std::string::npos);  // the text as the font's glyph outlines
  EXPECT_NE(a.find("id=\"surface1\""), std::string::npos);  // numbered per document, not per process
}

TEST(StudyPng, UnwritablePath_IsStudyIoNamingIt) {
  Canvas c(10, 10);
  try {
    write_png(c, "/nonexistent-dir/f.png");
    FAIL() << "no error";
  } catch (const reach::Error& e) {
    EXPECT_EQ(e.code(), "study.io");
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/f.png"), std::string::npos) << e.what();
  }
  EXPECT_THROW(write_png(c, "/tmp/f.png", 0.0), reach::InvalidArgument);
}

}  // namespace
