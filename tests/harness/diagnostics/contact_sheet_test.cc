#include "harness/diagnostics/contact_sheet.h"

#include <cairo.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "tests/support/temp_folder.h"

namespace eh::harness {
namespace {

TEST(ContactSheet, TilesFramesWithGaps) {
  RgbFrame a{2, 1, {1, 1, 1, 2, 2, 2}}, b{2, 1, {3, 3, 3, 4, 4, 4}};
  const auto t = Tile({a, b, a}, 2);
  EXPECT_EQ(t.width, 2 * 2 + 2);
  EXPECT_EQ(t.height, 2 * 1 + 2);
  EXPECT_EQ(t.rgb[0], 1);
  EXPECT_EQ(t.rgb[(0 * t.width + 4) * 3], 3);    // second tile starts after the 2-pixel gap
  EXPECT_EQ(t.rgb[(0 * t.width + 2) * 3], 255);  // the gap is white
  EXPECT_EQ(t.rgb[(3 * t.width + 1) * 3], 2);    // third tile on the second row
}

TEST(ContactSheet, RendersARealEpisodeToPng) {
  ContactSheetRequest req;
  req.task = "dmc/cartpole-swingup";
  req.env.render.width = req.env.render.height = 48;
  req.env.state = false;
  req.steps = 40;
  req.frames = 4;
  req.columns = 4;
  auto sheet = RenderContactSheet(req);
  ASSERT_TRUE(sheet) << sheet.error().message;
  EXPECT_EQ(sheet->width, 4 * 48 + 3 * 2);
  EXPECT_EQ(sheet->height, 48);
  // Frames differ over the episode (the pole swings under random actions).
  int differing = 0;
  for (int y = 0; y < 48; ++y) {
    for (int x = 0; x < 48 * 3; ++x) {
      const size_t first = static_cast<size_t>(y * sheet->width * 3 + x);
      const size_t last = first + static_cast<size_t>(3 * (48 + 2) * 3);
      differing += sheet->rgb[first] != sheet->rgb[last];
    }
  }
  EXPECT_GT(differing, 20);
  const eh::testing::TempFolder dir("eh_sheet_");
  const std::string path = (dir.path() / "sheet.png").string();
  ASSERT_TRUE(WritePng(*sheet, path));
  // Read back with cairo's own PNG decoder (libpng), pixel for pixel.
  cairo_surface_t* back = cairo_image_surface_create_from_png(path.c_str());
  ASSERT_EQ(cairo_surface_status(back), CAIRO_STATUS_SUCCESS);
  EXPECT_EQ(cairo_image_surface_get_width(back), sheet->width);
  EXPECT_EQ(cairo_image_surface_get_height(back), sheet->height);
  cairo_surface_flush(back);
  const unsigned char* px = cairo_image_surface_get_data(back);
  const int stride = cairo_image_surface_get_stride(back);
  int mismatched = 0;
  for (int y = 0; y < sheet->height; ++y) {
    for (int x = 0; x < sheet->width; ++x) {
      uint32_t argb;
      std::memcpy(&argb, px + y * stride + 4 * x, 4);
      const size_t i = static_cast<size_t>((y * sheet->width + x) * 3);
      mismatched += ((argb >> 16) & 0xff) != sheet->rgb[i] ||
                    ((argb >> 8) & 0xff) != sheet->rgb[i + 1] || (argb & 0xff) != sheet->rgb[i + 2];
    }
  }
  cairo_surface_destroy(back);
  EXPECT_EQ(mismatched, 0);
  EXPECT_FALSE(WritePng(*sheet, (dir.path() / "missing-dir" / "sheet.png").string()));
  req.task = "dmc/cartpole-swingpu";
  EXPECT_FALSE(RenderContactSheet(req));
}

}  // namespace
}  // namespace eh::harness
