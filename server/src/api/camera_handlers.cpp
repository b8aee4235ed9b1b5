#include <cmath>
#include <cstring>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/colour_fit.hpp"
#include "youbot/server/api/error_response.hpp"
#include "youbot/server/api/services.hpp"
#include "youbot/server/net/stream_hub.hpp"

namespace youbot::server {

using nlohmann::json;
using Frame = std::shared_ptr<const core::RgbdFrame>;

namespace {

ApiResponse ColourPutError(const core::Error& e) {
  if (e.Is(core::Condition::kLimitReached)) {
    return ErrorResponse(http::status::conflict, "limit_reached", e.message, {{"limit", ColourRegistry::kMaxColours}});
  }
  return ErrorResponse(e);
}

tl::expected<Frame, ApiResponse> LiveFrame(Services& sv) {
  // Not through the loop: during a task's perception a cycle can take seconds (issue 17), and a
  // camera request waiting for it timed out with 503.
  auto f = sv.loop.ReadCamera();
  if (!f) return tl::unexpected(ErrorResponse(f.error()));
  return std::make_shared<const core::RgbdFrame>(std::move(*f));
}

ApiResponse Binary(const std::string& type, std::string bytes) {
  ApiResponse r;
  r.content_type = type;
  r.raw = std::move(bytes);
  return r;
}

std::string Encode(const std::string& ext, const cv::Mat& image) {
  std::vector<uchar> out;
  cv::imencode(ext, image, out);
  return std::string(out.begin(), out.end());
}

// Colour filter from ?colour=NAME or explicit ranges (?hue_lo=..&hue_hi=..&sat_lo=.. ...).
tl::expected<perception::ColourFilter, ApiResponse> FilterFromQuery(const ApiRequest& r, Services& sv) {
  if (const auto it = r.query.find("colour"); it != r.query.end()) {
    const auto f = sv.colours.Get(it->second);
    if (!f) return tl::unexpected(ErrorResponse(f.error()));
    return *f;
  }
  perception::ColourFilter f;
  const std::tuple<const char*, double*, double, double> fields[] = {
      {"hue_lo", &f.hue[0], 0, 360},        {"hue_hi", &f.hue[1], 0, 360},
      {"sat_lo", &f.saturation[0], 0, 1},   {"sat_hi", &f.saturation[1], 0, 1},
      {"light_lo", &f.lightness[0], 0, 1},  {"light_hi", &f.lightness[1], 0, 1}};
  int given = 0;
  for (const auto& [key, out, lo, hi] : fields) {
    const auto v = codec::QueryNumber(r, key, lo, hi);
    if (!v) return tl::unexpected(v.error());
    if (*v) {
      *out = **v;
      ++given;
    }
  }
  if (given == 0) {
    return tl::unexpected(codec::InvalidField("colour", "give ?colour=NAME or hue_lo/hue_hi/sat_lo/sat_hi/light_lo/light_hi"));
  }
  if (auto ok = perception::ValidateColourFilter(f); !ok) {
    return tl::unexpected(codec::InvalidField("colour", ok.error().message));
  }
  return f;
}

}  // namespace

void RegisterCameraRoutes(Router& router, Services& sv) {
  router.Add(http::verb::get, "/api/v1/camera/info", Access::kViewer, [&sv](const ApiRequest&) {
    const auto f = LiveFrame(sv);
    if (!f) return f.error();
    const auto& K = (*f)->intrinsics;
    return codec::Ok({{"time", (*f)->time},
                      {"width", K.width}, {"height", K.height},
                      {"fx", K.fx}, {"fy", K.fy}, {"cx", K.cx}, {"cy", K.cy},
                      {"pose", codec::ToJson((*f)->X_WC)},
                      {"frame", "world"}});
  });

  router.Add(http::verb::get, "/api/v1/camera/rgb.jpg", Access::kViewer, [&sv](const ApiRequest&) {
    const auto f = LiveFrame(sv);
    if (!f) return f.error();
    const auto& K = (*f)->intrinsics;
    cv::Mat rgb(K.height, K.width, CV_8UC3, const_cast<std::uint8_t*>((*f)->rgb.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    return Binary("image/jpeg", Encode(".jpg", bgr));
  });

  router.Add(http::verb::get, "/api/v1/camera/depth.png", Access::kViewer, [&sv](const ApiRequest&) {
    const auto f = LiveFrame(sv);
    if (!f) return f.error();
    const auto& K = (*f)->intrinsics;
    cv::Mat mm(K.height, K.width, CV_16UC1);
    for (int i = 0; i < K.width * K.height; ++i) {
      const double z = (*f)->depth[i];
      mm.at<std::uint16_t>(i / K.width, i % K.width) =
          z > 0 && std::isfinite(z) ? static_cast<std::uint16_t>(std::min(65535.0, std::round(z * 1000))) : 0;
    }
    return Binary("image/png", Encode(".png", mm));
  });

  auto mask = [&sv](const ApiRequest& r, bool as_json) -> ApiResponse {
    const auto filter = FilterFromQuery(r, sv);
    if (!filter) return filter.error();
    const auto f = LiveFrame(sv);
    if (!f) return f.error();
    const auto& K = (*f)->intrinsics;
    const std::vector<std::uint8_t> m = perception::CalcColourMask((*f)->rgb, K.width, K.height, *filter);
    long count = 0;
    double su = 0, sv_ = 0;
    for (int i = 0; i < K.width * K.height; ++i) {
      if (m[i]) {
        ++count;
        su += i % K.width;
        sv_ += i / K.width;
      }
    }
    if (as_json) {
      json j = {{"pixels", count}, {"fraction", double(count) / (K.width * K.height)}, {"width", K.width},
                {"height", K.height}, {"filter", ToJson(*filter)}};
      j["centroid"] = count ? json{{"u", su / count}, {"v", sv_ / count}} : json(nullptr);
      return codec::Ok(j);
    }
    cv::Mat img(K.height, K.width, CV_8UC1);
    for (int i = 0; i < K.width * K.height; ++i) img.at<std::uint8_t>(i / K.width, i % K.width) = m[i] ? 255 : 0;
    return Binary("image/png", Encode(".png", img));
  };
  router.Add(http::verb::get, "/api/v1/camera/mask.png", Access::kViewer,
             [mask](const ApiRequest& r) { return mask(r, false); });
  router.Add(http::verb::get, "/api/v1/camera/mask.json", Access::kViewer,
             [mask](const ApiRequest& r) { return mask(r, true); });

  router.Add(http::verb::get, "/api/v1/camera/cloud.pcd", Access::kViewer, [&sv](const ApiRequest&) {
    const auto f = LiveFrame(sv);
    if (!f) return f.error();
    const std::vector<CloudPointRgb> pts = BackProject(**f);
    std::string out = "# .PCD v0.7 - youbot-server camera cloud in world [m]\nVERSION 0.7\nFIELDS x y z rgb\n"
                      "SIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH " + std::to_string(pts.size()) +
                      "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(pts.size()) + "\nDATA binary\n";
    for (const CloudPointRgb& p : pts) {
      const std::uint32_t rgb = (std::uint32_t(p.r) << 16) | (std::uint32_t(p.g) << 8) | p.b;
      out.append(reinterpret_cast<const char*>(&p.x), 12);
      out.append(reinterpret_cast<const char*>(&rgb), 4);
    }
    return Binary("application/octet-stream", std::move(out));
  });

  router.Add(http::verb::get, "/api/v1/camera/cloud.ply", Access::kViewer, [&sv](const ApiRequest&) {
    const auto f = LiveFrame(sv);
    if (!f) return f.error();
    const std::vector<CloudPointRgb> pts = BackProject(**f);
    std::string out = "ply\nformat binary_little_endian 1.0\ncomment youbot-server camera cloud in world [m]\n"
                      "element vertex " + std::to_string(pts.size()) +
                      "\nproperty float x\nproperty float y\nproperty float z\n"
                      "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
    for (const CloudPointRgb& p : pts) {
      out.append(reinterpret_cast<const char*>(&p.x), 12);
      out.push_back(static_cast<char>(p.r));
      out.push_back(static_cast<char>(p.g));
      out.push_back(static_cast<char>(p.b));
    }
    return Binary("application/octet-stream", std::move(out));
  });
}

void RegisterColourRoutes(Router& router, Services& sv) {
  router.Add(http::verb::get, "/api/v1/colours", Access::kViewer, [&sv](const ApiRequest&) {
    json out = json::object();
    for (const auto& [name, f] : sv.colours.All()) out[name] = ToJson(f);
    return codec::Ok({{"colours", out}});
  });
  router.Add(http::verb::get, "/api/v1/colours/{name}", Access::kViewer, [&sv](const ApiRequest& r) {
    const auto f = sv.colours.Get(r.path_params.at("name"));
    if (!f) return ErrorResponse(f.error());
    json j = ToJson(*f);
    j["name"] = r.path_params.at("name");
    return codec::Ok(j);
  });
  router.Add(http::verb::put, "/api/v1/colours/{name}", Access::kOperator, [&sv](const ApiRequest& r) {
    const std::string& name = r.path_params.at("name");
    if (!ColourRegistry::IsValidName(name)) return codec::InvalidField("name", "1-32 characters of a-z, 0-9, _ and -");
    const auto body = codec::ParseObject(r.body);
    if (!body) return body.error();
    const auto f = ColourFilterFromJson(*body);
    if (!f) return codec::InvalidField(f.error().first, f.error().second);
    if (auto ok = sv.colours.Put(name, *f); !ok) return ColourPutError(ok.error());
    json j = ToJson(*f);
    j["name"] = name;
    return codec::Ok(j);
  });
  router.Add(http::verb::delete_, "/api/v1/colours/{name}", Access::kOperator, [&sv](const ApiRequest& r) {
    const auto deleted = sv.colours.Delete(r.path_params.at("name"));
    if (!deleted) return ErrorResponse(deleted.error());
    if (!*deleted) return ErrorResponse(core::Error{core::ErrorCode::kNotFound, "no colour named '" + r.path_params.at("name") + "'", "colour"});
    return codec::Ok({{"deleted", r.path_params.at("name")}});
  });
  // Undo of the last change of a colour (PUT, a stored sample or DELETE): the server keeps the
  // filter it replaced (in memory, one step per name) and puts it back, or deletes a new name.
  router.Add(http::verb::post, "/api/v1/colours/{name}/undo", Access::kOperator, [&sv](const ApiRequest& r) {
    const std::string& name = r.path_params.at("name");
    const auto undone = sv.colours.Undo(name);
    if (!undone) return ErrorResponse(undone.error());
    json j = {{"name", name}, {"restored", *undone ? ToJson(**undone) : json(nullptr)}, {"deleted", !*undone}};
    return codec::Ok(j);
  });
  router.Add(http::verb::post, "/api/v1/colours/defaults", Access::kOperator, [&sv](const ApiRequest&) {
    if (auto ok = sv.colours.RestoreDefaults(); !ok) return ErrorResponse(ok.error());
    json out = json::object();
    for (const auto& [name, f] : sv.colours.All()) out[name] = ToJson(f);
    return codec::Ok({{"colours", out}});
  });
  router.Add(http::verb::post, "/api/v1/colours/{name}/sample", Access::kOperator, [&sv](const ApiRequest& r) {
    const std::string& name = r.path_params.at("name");
    if (!ColourRegistry::IsValidName(name)) return codec::InvalidField("name", "1-32 characters of a-z, 0-9, _ and -");
    const auto body = codec::ParseObject(r.body);
    if (!body) return body.error();
    if (auto bad = codec::RejectUnknownKeys(*body, "", {"u", "v", "radius", "region", "tolerance", "preview"})) {
      return *bad;
    }
    for (const char* key : {"region", "preview"}) {
      if (body->contains(key) && !(*body)[key].is_boolean()) return codec::InvalidField(key, "true or false");
    }
    const bool region = body->value("region", false), preview = body->value("preview", false);
    const auto f = LiveFrame(sv);
    if (!f) return f.error();
    const auto& K = (*f)->intrinsics;
    const auto u = codec::ReadNumber(*body, "u", std::nullopt, 0, K.width - 1);
    if (!u) return u.error();
    const auto v = codec::ReadNumber(*body, "v", std::nullopt, 0, K.height - 1);
    if (!v) return v.error();
    if (region) {  // the region grown from the click, robust statistics; stored only without preview
      if (body->contains("radius")) return codec::InvalidField("radius", "only without region");
      const auto tolerance = codec::ReadNumber(*body, "tolerance", 20.0, 1, 100);
      if (!tolerance) return tolerance.error();
      const auto fit = FitColourRegion((*f)->rgb, K.width, K.height, static_cast<int>(std::round(*u)),
                                       static_cast<int>(std::round(*v)), *tolerance);
      if (!fit) return ErrorResponse(fit.error());
      if (!preview) {
        if (auto ok = sv.colours.Put(name, fit->filter); !ok) return ColourPutError(ok.error());
      }
      json j = ToJson(fit->filter);
      j["name"] = name;
      j["stored"] = !preview;
      j["tolerance"] = *tolerance;
      j["region_pixels"] = fit->region_pixels;
      j["region_matched"] = fit->region_matched;
      j["pixels"] = fit->mask_pixels;
      j["fraction"] = double(fit->mask_pixels) / (K.width * K.height);
      j["width"] = K.width;
      j["height"] = K.height;
      return codec::Ok(j);
    }
    if (body->contains("tolerance") || preview) {
      return codec::InvalidField(body->contains("tolerance") ? "tolerance" : "preview", "only with region: true");
    }
    const auto radius = codec::ReadNumber(*body, "radius", 3.0, 0, 50);
    if (!radius) return radius.error();
    std::vector<std::uint8_t> samples;
    const int R = static_cast<int>(std::ceil(*radius));
    for (int dv = -R; dv <= R; ++dv) {
      for (int du = -R; du <= R; ++du) {
        if (du * du + dv * dv > *radius * *radius) continue;
        const int uu = static_cast<int>(std::round(*u)) + du, vv = static_cast<int>(std::round(*v)) + dv;
        if (uu < 0 || vv < 0 || uu >= K.width || vv >= K.height) continue;
        const size_t i = 3 * (static_cast<size_t>(vv) * K.width + uu);
        samples.insert(samples.end(), (*f)->rgb.begin() + i, (*f)->rgb.begin() + i + 3);
      }
    }
    const auto fitted = perception::FitColourFilter(samples);
    if (!fitted) return ErrorResponse(fitted.error());
    if (auto ok = sv.colours.Put(name, *fitted); !ok) return ColourPutError(ok.error());
    json j = ToJson(*fitted);
    j["name"] = name;
    j["samples"] = samples.size() / 3;
    return codec::Ok(j);
  });
}

}  // namespace youbot::server
