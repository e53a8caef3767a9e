#pragma once
// A small XML well-formedness check for the SVG tests (no XML library is a
// dependency): one root element, balanced and properly nested tags, quoted
// attributes without '<', only the five predefined or numeric entities, no
// text outside the root, comments and the XML declaration skipped.
#include <cctype>
#include <string>
#include <vector>

namespace magcal::test {

/// "" when `doc` is well formed as above, else what is wrong and the byte offset.
inline std::string xml_problem(const std::string& doc) {
  std::vector<std::string> stack;
  bool root_seen = false;
  auto at = [](std::size_t i) { return " at byte " + std::to_string(i); };
  auto entity_ok = [&](std::size_t i, std::size_t& end) {
    const std::size_t semi = doc.find(';', i);
    if (semi == std::string::npos || semi - i > 10) return false;
    const std::string e = doc.substr(i + 1, semi - i - 1);
    end = semi + 1;
    if (e == "amp" || e == "lt" || e == "gt" || e == "quot" || e == "apos") return true;
    if (e.size() >= 2 && e[0] == '#') {
      const bool hex = e[1] == 'x';
      const std::size_t from = hex ? 2 : 1;
      if (e.size() <= from) return false;
      for (std::size_t k = from; k < e.size(); ++k)
        if (!(hex ? std::isxdigit(static_cast<unsigned char>(e[k])) : std::isdigit(static_cast<unsigned char>(e[k]))))
          return false;
      return true;
    }
    return false;
  };
  auto name_char = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == ':' || c == '.';
  };
  std::size_t i = 0;
  const std::size_t n = doc.size();
  while (i < n) {
    const char c = doc[i];
    if (c == '<') {
      if (doc.compare(i, 5, "<?xml") == 0) {
        const std::size_t e = doc.find("?>", i);
        if (e == std::string::npos || i != 0) return "misplaced or unterminated XML declaration" + at(i);
        i = e + 2;
        continue;
      }
      if (doc.compare(i, 4, "<!--") == 0) {
        const std::size_t e = doc.find("-->", i + 4);
        if (e == std::string::npos) return "unterminated comment" + at(i);
        i = e + 3;
        continue;
      }
      const bool closing = i + 1 < n && doc[i + 1] == '/';
      std::size_t j = i + (closing ? 2 : 1);
      const std::size_t name_start = j;
      while (j < n && name_char(doc[j])) ++j;
      const std::string name = doc.substr(name_start, j - name_start);
      if (name.empty() || std::isdigit(static_cast<unsigned char>(name[0]))) return "bad tag name" + at(i);
      if (closing) {
        while (j < n && std::isspace(static_cast<unsigned char>(doc[j]))) ++j;
        if (j >= n || doc[j] != '>') return "bad closing tag </" + name + at(i);
        if (stack.empty() || stack.back() != name)
          return "closing </" + name + "> does not match <" + (stack.empty() ? "" : stack.back()) + ">" + at(i);
        stack.pop_back();
        i = j + 1;
        continue;
      }
      // Attributes.
      std::vector<std::string> attrs;
      for (;;) {
        const std::size_t ws = j;
        while (j < n && std::isspace(static_cast<unsigned char>(doc[j]))) ++j;
        if (j >= n) return "unterminated tag <" + name + at(i);
        if (doc[j] == '>' || (doc[j] == '/' && j + 1 < n && doc[j + 1] == '>')) break;
        if (j == ws) return "no space before attribute in <" + name + at(j);
        const std::size_t a = j;
        while (j < n && name_char(doc[j])) ++j;
        const std::string attr = doc.substr(a, j - a);
        if (attr.empty() || j >= n || doc[j] != '=') return "bad attribute in <" + name + at(a);
        for (const std::string& seen : attrs)
          if (seen == attr) return "duplicate attribute " + attr + " in <" + name + at(a);
        attrs.push_back(attr);
        ++j;
        if (j >= n || (doc[j] != '"' && doc[j] != '\'')) return "unquoted attribute " + attr + at(j);
        const char q = doc[j++];
        while (j < n && doc[j] != q) {
          if (doc[j] == '<') return "'<' in attribute " + attr + at(j);
          if (doc[j] == '&') {
            std::size_t e = 0;
            if (!entity_ok(j, e)) return "bad entity in attribute " + attr + at(j);
            j = e;
            continue;
          }
          ++j;
        }
        if (j >= n) return "unterminated attribute " + attr + at(a);
        ++j;
      }
      const bool self_closing = doc[j] == '/';
      if (stack.empty()) {
        if (root_seen) return "second root element <" + name + ">" + at(i);
        root_seen = true;
      }
      if (!self_closing) stack.push_back(name);
      i = j + (self_closing ? 2 : 1);
      continue;
    }
    if (c == '&') {
      std::size_t e = 0;
      if (!entity_ok(i, e)) return "bad entity" + at(i);
      if (stack.empty()) return "text outside the root element" + at(i);
      i = e;
      continue;
    }
    if (c == '>') return "stray '>' in text" + at(i);  // legal XML, but never written by svg_plot
    if (stack.empty() && !std::isspace(static_cast<unsigned char>(c))) return "text outside the root element" + at(i);
    ++i;
  }
  if (!stack.empty()) return "unclosed <" + stack.back() + ">";
  if (!root_seen) return "no root element";
  return "";
}

}  // namespace magcal::test
