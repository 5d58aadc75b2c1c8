#include "core/film.h"

namespace caustic {

Film::Film(int width, int height, FilmLayers layers)
    : width_(width), height_(height), layers_(layers), pixels_(static_cast<size_t>(width) * height) {
  if (layers_.albedo || layers_.normal || layers_.depth) aux_.resize(pixels_.size());
}

void Film::add_aux(int x, int y, Color albedo, Vec3 normal, float depth) {
  if (aux_.empty()) return;
  Aux& a = aux_[static_cast<size_t>(y) * width_ + x];
  for (int c = 0; c < 3; ++c) {
    a.albedo[c] += albedo[c];
    a.normal[c] += normal[c];
  }
  a.depth += depth;
  a.count += 1;
}

Color Film::value(int x, int y) const {
  const Pixel& p = pixels_[static_cast<size_t>(y) * width_ + x];
  Color c;
  for (int i = 0; i < 3; ++i) {
    double v = p.count > 0 ? p.sum[i] / p.count : 0.0;
    if (splat_paths_ > 0) v += p.splat[i] / splat_paths_;
    c[i] = static_cast<float>(v);
  }
  return c;
}

Color Film::variance_of_mean(int x, int y) const {
  const Pixel& p = pixels_[static_cast<size_t>(y) * width_ + x];
  Color c;
  if (p.count < 2) return c;
  for (int i = 0; i < 3; ++i) {
    double mean = p.sum[i] / p.count;
    double var = (p.sum2[i] - p.count * mean * mean) / (p.count - 1);
    c[i] = static_cast<float>(std::max(var, 0.0) / p.count);
  }
  return c;
}

Image Film::develop() const {
  Image img;
  img.width = width_;
  img.height = height_;
  img.channels = {"R", "G", "B"};
  if (layers_.albedo) img.channels.insert(img.channels.end(), {"albedo.R", "albedo.G", "albedo.B"});
  if (layers_.normal) img.channels.insert(img.channels.end(), {"normal.X", "normal.Y", "normal.Z"});
  if (layers_.depth) img.channels.push_back("depth.Z");
  if (layers_.variance) img.channels.insert(img.channels.end(), {"variance.R", "variance.G", "variance.B"});
  const size_t nc = img.channels.size();
  img.pixels.assign(static_cast<size_t>(width_) * height_ * nc, 0.0f);
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      float* out = &img.pixels[(static_cast<size_t>(y) * width_ + x) * nc];
      Color v = value(x, y);
      size_t k = 0;
      for (int c = 0; c < 3; ++c) out[k++] = v[c];
      const Aux* a = aux_.empty() ? nullptr : &aux_[static_cast<size_t>(y) * width_ + x];
      double inv = (a && a->count) ? 1.0 / a->count : 0.0;
      if (layers_.albedo)
        for (int c = 0; c < 3; ++c) out[k++] = static_cast<float>(a->albedo[c] * inv);
      if (layers_.normal)
        for (int c = 0; c < 3; ++c) out[k++] = static_cast<float>(a->normal[c] * inv);
      if (layers_.depth) out[k++] = static_cast<float>(a->depth * inv);
      if (layers_.variance) {
        Color var = variance_of_mean(x, y);
        for (int c = 0; c < 3; ++c) out[k++] = var[c];
      }
    }
  return img;
}

}  // namespace caustic
