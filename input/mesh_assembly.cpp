// Turns a reader's raw arrays into a valid Mesh: per-triangle validation and
// counting, compaction of unused vertices, normal and colour policy.
// O(vertices + triangles) time, one extra index array of memory.
#include "input/mesh_assembly.h"

#include <cctype>

#include <charconv>
#include <cmath>
#include <cstdio>

namespace tessera {

bool parseDouble(std::string_view text, double& out) {
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
    if (!text.empty() && (text.front() == '-' || text.front() == '+')) return false;
  }
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, out, std::chars_format::general);
  if (ec == std::errc::result_out_of_range && ptr == end) {
    // from_chars leaves `out` untouched here: an overflow becomes a
    // non-finite value (dropped later), an underflow becomes zero.
    const std::size_t e = text.find_first_of("eE");
    const bool tiny = e != std::string_view::npos && e + 1 < text.size() && text[e + 1] == '-';
    out = tiny ? 0.0 : (text.front() == '-' ? -HUGE_VAL : HUGE_VAL);
    return true;
  }
  return ec == std::errc() && ptr == end;
}

bool parseInt(std::string_view text, std::int64_t& out) {
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
    if (!text.empty() && (text.front() == '-' || text.front() == '+')) return false;
  }
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, out);
  return ec == std::errc() && ptr == end;
}

std::string_view nextToken(std::string_view& rest) {
  std::size_t i = 0;
  while (i < rest.size() && (rest[i] == ' ' || rest[i] == '\t')) ++i;
  std::size_t j = i;
  while (j < rest.size() && rest[j] != ' ' && rest[j] != '\t') ++j;
  const std::string_view token = rest.substr(i, j - i);
  rest.remove_prefix(j);
  return token;
}

std::string quoted(std::string_view text) {
  constexpr std::size_t kMaxChars = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < text.size() && i < kMaxChars; ++i) {
    const unsigned char ch = static_cast<unsigned char>(text[i]);
    if (ch >= 0x20 && ch < 0x7f) {
      out += static_cast<char>(ch);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02X", ch);
      out += hex;
    }
  }
  if (text.size() > kMaxChars) out += "...";
  out += "'";
  return out;
}

Mesh MeshAssembly::finish(const std::string& path, ReadReport* out_report) {
  const std::size_t n = positions.size();
  if (n >= kBadIndex) {
    throw InputError(path + ": " + std::to_string(n) + " vertices: more than 32-bit indices can address");
  }
  std::vector<std::uint8_t> non_finite(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3& p = positions[i];
    non_finite[i] = !(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
  }

  // Validate in place: kept triangles are moved to the front of `corners`.
  std::size_t kept = 0;
  for (std::size_t t = 0; t + 2 < corners.size(); t += 3) {
    const std::uint32_t a = corners[t], b = corners[t + 1], c = corners[t + 2];
    const bool bad_index = a >= n || b >= n || c >= n;
    if (keepTriangle(report, bad_index, !bad_index && (non_finite[a] || non_finite[b] || non_finite[c]),
                     a == b || b == c || a == c)) {
      corners[kept++] = a;
      corners[kept++] = b;
      corners[kept++] = c;
    }
  }
  corners.resize(kept);
  report.triangles = kept / 3;
  if (out_report != nullptr) *out_report = report;
  if (kept == 0) {
    if (report.degenerate_dropped + report.bad_index_dropped + report.non_finite_dropped == 0) {
      throw InputError(path + ": no faces: the file has " + std::to_string(n) + " vertices and no triangles to draw");
    }
    throw InputError(path + ": no usable triangles: " + report.summary());
  }

  // Compact: keep only vertices that a kept triangle uses, in file order.
  std::vector<std::uint32_t> remap(n, kBadIndex);
  for (std::uint32_t v : corners) remap[v] = 0;
  std::uint32_t used = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (remap[i] == 0) remap[i] = used++;
  }
  const bool keep_normals = normals.size() == n;
  const bool keep_colors = colors.size() == n;
  if (used != n) {
    for (std::size_t i = 0; i < n; ++i) {
      if (remap[i] == kBadIndex) continue;
      positions[remap[i]] = positions[i];
      if (keep_normals) normals[remap[i]] = normals[i];
      if (keep_colors) colors[remap[i]] = colors[i];
    }
    for (std::uint32_t& v : corners) v = remap[v];
  }

  Mesh mesh;
  positions.resize(used);
  mesh.positions = std::move(positions);
  mesh.indices = std::move(corners);
  if (keep_colors) {
    colors.resize(used);
    mesh.colors = std::move(colors);
  }
  bool normals_ok = keep_normals;
  if (normals_ok) {
    normals.resize(used);
    for (glm::vec3& nv : normals) {
      const double x = nv.x, y = nv.y, z = nv.z;
      const double len = std::sqrt(x * x + y * y + z * z);
      if (!std::isfinite(len) || len < 1e-20) {
        normals_ok = false;
        break;
      }
      nv = glm::vec3(static_cast<float>(x / len), static_cast<float>(y / len), static_cast<float>(z / len));
    }
  }
  if (normals_ok) mesh.normals = std::move(normals);
  return mesh;
}

std::uint8_t toChannel8(double scaled) {
  if (!(scaled > 0.0)) return 0;
  if (scaled >= 255.0) return 255;
  return static_cast<std::uint8_t>(std::lround(scaled));
}

std::string meshExtension(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  std::string ext;
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) {
    ext = path.substr(dot);
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  }
  return ext;
}

void refuseMeshExtension(const std::string& path, const std::string& ext) {
  throw InputError(path + ": unknown mesh file extension " + (ext.empty() ? std::string("(none)") : "'" + ext + "'") +
                   "; valid extensions: .obj, .ply, .stl (case-insensitive)");
}

}  // namespace tessera
