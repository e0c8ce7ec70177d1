#include "dlvins/bench/report.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "dlvins/core/error.h"

namespace dlvins::bench {
namespace {

struct Stats {
  double mean = NAN, std = NAN;
};

Stats stats(const std::vector<double>& v) {
  Stats s;
  if (v.empty()) return s;
  double sum = 0;
  for (const double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  double ss = 0;
  for (const double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
  return s;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <class T>
void addUnique(std::vector<T>& v, const T& x) {
  if (std::find(v.begin(), v.end(), x) == v.end()) v.push_back(x);
}

/// A rendered table: text cells with marks, rendered per format.
struct Table {
  std::string title;
  std::vector<std::string> group_header;  ///< one per column (e.g. the mode), "" = none; spans merge equal neighbours
  std::vector<std::string> header;        ///< first column included
  struct Entry {
    std::string text;
    int rank = 0;  ///< 1 best (bold), 2 second (underlined)
    bool failure = false;
  };
  std::vector<std::vector<Entry>> rows;
  std::vector<std::size_t> rule_before;  ///< row indices with a rule above (median rows)
  std::string note;
};

std::string latexEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '_' || c == '%' || c == '&' || c == '#' || c == '$' || c == '{' || c == '}') out += '\\';
    if (c == '~' || c == '^' || c == '\\' || c == '<' || c == '>' || c == '|') {
      out += c == '~'    ? "\\textasciitilde{}"
             : c == '^'  ? "\\textasciicircum{}"
             : c == '<'  ? "\\textless{}"
             : c == '>'  ? "\\textgreater{}"
             : c == '|'  ? "\\textbar{}"
                         : "\\textbackslash{}";
      continue;
    }
    out += c;
  }
  return out;
}

std::string renderMarkdown(const Table& t) {
  std::string out = "### " + t.title + "\n\n|";
  for (std::size_t c = 0; c < t.header.size(); ++c) {
    const std::string& g = c < t.group_header.size() ? t.group_header[c] : "";
    out += " " + (g.empty() ? t.header[c] : g + " " + t.header[c]) + " |";
  }
  out += "\n|";
  for (std::size_t c = 0; c < t.header.size(); ++c) out += c == 0 ? ":---|" : "---:|";
  out += "\n";
  for (const auto& row : t.rows) {
    out += "|";
    for (const auto& e : row) {
      std::string text;
      for (const char ch : e.failure ? std::string("×") : e.text) text += ch == '|' ? std::string("\\|") : std::string(1, ch);
      if (e.rank == 1) text = "**" + text + "**";
      if (e.rank == 2) text = "<u>" + text + "</u>";
      out += " " + text + " |";
    }
    out += "\n";
  }
  if (!t.note.empty()) out += "\n" + t.note + "\n";
  return out + "\n";
}

std::string renderLatex(const Table& t) {
  const std::size_t n = t.header.size();
  std::string out = "% " + t.title + "\n\\begin{table}[t]\n\\centering\n\\caption{" + latexEscape(t.title) +
                    "}\n\\begin{tabular}{l" + std::string(n - 1, 'c') + "}\n\\hline\n";
  bool any_group = false;
  for (const auto& g : t.group_header) any_group = any_group || !g.empty();
  if (any_group) {
    out += " ";
    for (std::size_t c = 1; c < n;) {
      std::size_t e = c;
      while (e < n && t.group_header[e] == t.group_header[c]) ++e;
      out += fmt::format(" & \\multicolumn{{{}}}{{c}}{{{}}}", e - c, latexEscape(t.group_header[c]));
      c = e;
    }
    out += " \\\\\n";
  }
  for (std::size_t c = 0; c < n; ++c) out += (c ? " & " : "") + latexEscape(t.header[c]);
  out += " \\\\\n\\hline\n";
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    if (std::find(t.rule_before.begin(), t.rule_before.end(), r) != t.rule_before.end()) out += "\\hline\n";
    for (std::size_t c = 0; c < t.rows[r].size(); ++c) {
      const auto& e = t.rows[r][c];
      std::string text = e.failure ? "$\\times$" : latexEscape(e.text);
      if (!e.failure) {
        const auto pm = text.find("±");
        if (pm != std::string::npos) text.replace(pm, std::string("±").size(), "$\\pm$");
      }
      if (e.rank == 1) text = "\\textbf{" + text + "}";
      if (e.rank == 2) text = "\\underline{" + text + "}";
      out += (c ? " & " : "") + text;
    }
    out += " \\\\\n";
  }
  out += "\\hline\n\\end{tabular}\n";
  if (!t.note.empty()) out += "\\\\[2pt]{\\footnotesize " + latexEscape(t.note) + "}\n";
  return out + "\\end{table}\n\n";
}

/// Marks the best (1) and second best (2) of each row among the columns of one group.
void rank(Table& t) {
  for (auto& row : t.rows) {
    std::map<std::string, std::vector<std::pair<double, std::size_t>>> by_group;
    for (std::size_t c = 1; c < row.size(); ++c) {
      if (row[c].failure || row[c].text == "-" || row[c].text.empty()) continue;
      if (row[c].text.find('(') != std::string::npos) continue;  // an incomplete median is not ranked
      const double v = std::strtod(row[c].text.c_str(), nullptr);
      by_group[c < t.group_header.size() ? t.group_header[c] : ""].emplace_back(v, c);
    }
    for (auto& [g, values] : by_group) {
      std::size_t columns = 0;  // of this group in the row (a lone survivor of several still wins)
      for (std::size_t c = 1; c < row.size(); ++c) columns += (c < t.group_header.size() ? t.group_header[c] : "") == g;
      if (columns < 2 || values.empty()) continue;
      std::stable_sort(values.begin(), values.end());
      // Every value equal to the best is bold; every value equal to the next distinct one underlined.
      const double best = values.front().first;
      double second = NAN;
      for (const auto& [v, c] : values) {
        if (v == best) {
          row[c].rank = 1;
        } else if (std::isnan(second) || v == second) {
          second = v;
          row[c].rank = 2;
        }
      }
    }
  }
}

struct Layout {
  std::vector<std::string> datasets, modes, configurations;
  std::map<std::string, std::string> group_of;
  std::map<std::tuple<std::string, std::string, std::string>, Cell> cells;  // dataset, mode, configuration
};

Layout layout(const std::vector<Cell>& cells) {
  Layout l;
  for (const auto& c : cells) {
    addUnique(l.datasets, c.dataset);
    addUnique(l.modes, c.mode);
    addUnique(l.configurations, c.configuration);
    l.group_of[c.dataset] = c.group;
    l.cells[{c.dataset, c.mode, c.configuration}] = c;
  }
  // The paper's order: stereo, then mono.
  std::stable_sort(l.modes.begin(), l.modes.end(), [](const std::string& a, const std::string& b) {
    return (a == "stereo" ? 0 : a == "mono" ? 1 : 2) < (b == "stereo" ? 0 : b == "mono" ? 1 : 2);
  });
  return l;
}

Table accuracyTable(const Layout& l, bool loop, const ReportOptions& o, double scale, int precision) {
  Table t;
  t.title = fmt::format("ATE RMSE [{}], {}: mean over repeats (± sample std); × = failed on a repeat", o.unit,
                        loop ? "loop-closed" : "odometry");
  t.header.push_back("sequence");
  t.group_header.push_back("");
  std::vector<std::pair<std::string, std::string>> columns;  // mode, configuration
  for (const auto& m : l.modes)
    for (const auto& c : l.configurations) {
      bool any = false;
      for (const auto& d : l.datasets) {
        const auto it = l.cells.find({d, m, c});
        if (it != l.cells.end() && (!loop || it->second.hasLoop())) any = true;
      }
      if (!any) continue;
      columns.emplace_back(m, c);
      t.header.push_back(c);
      t.group_header.push_back(m);
    }
  if (columns.empty()) return t;
  const auto fmtValue = [&](double mean, double std, std::size_t n_ok) {
    if (!std::isfinite(mean)) return std::string("-");
    if (n_ok > 1 && std::isfinite(std)) return fmt::format("{:.{}f} ± {:.{}f}", mean * scale, precision, std * scale, precision);
    return fmt::format("{:.{}f}", mean * scale, precision);
  };
  std::map<std::string, std::vector<std::string>> groups;
  std::vector<std::string> group_order;
  for (const auto& d : l.datasets) {
    addUnique(group_order, l.group_of.at(d));
    groups[l.group_of.at(d)].push_back(d);
  }
  for (const auto& g : group_order) {
    for (const auto& d : groups[g]) {
      std::vector<Table::Entry> row{{d}};
      for (const auto& [m, c] : columns) {
        const auto it = l.cells.find({d, m, c});
        if (it == l.cells.end()) {
          row.push_back({"-"});
          continue;
        }
        const Cell& cell = it->second;
        Table::Entry e;
        if (loop) {
          e.failure = cell.isFailure() || cell.loop_failed > 0;
          e.text = fmtValue(cell.ate_loop_mean, cell.ate_loop_std, cell.runs - cell.loop_failed);
        } else {
          e.failure = cell.isFailure();
          e.text = fmtValue(cell.ate_mean, cell.ate_std, cell.runs - cell.failed);
        }
        row.push_back(e);
      }
      t.rows.push_back(std::move(row));
    }
    if (groups[g].size() > 1) {  // the group's median over its sequences, failed ones left out
      t.rule_before.push_back(t.rows.size());
      std::vector<Table::Entry> row{{fmt::format("median {}", g)}};
      for (const auto& [m, c] : columns) {
        std::vector<double> v;
        std::size_t present = 0;
        for (const auto& d : groups[g]) {
          const auto it = l.cells.find({d, m, c});
          if (it == l.cells.end()) continue;
          ++present;
          if (it->second.isFailure()) continue;
          const double x = loop ? it->second.ate_loop_mean : it->second.ate_mean;
          if (std::isfinite(x) && !(loop && it->second.loop_failed)) v.push_back(x);
        }
        Table::Entry e;
        e.failure = v.empty();
        // Over the sequences that did not fail; "(k/N)" says when some did (and it is not ranked).
        if (!v.empty())
          e.text = fmt::format("{:.{}f}", median(v) * scale, precision) +
                   (v.size() < present ? fmt::format(" ({}/{})", v.size(), present) : "");
        row.push_back(e);
      }
      t.rows.push_back(std::move(row));
    }
  }
  rank(t);
  t.note = "Bold: best of the row within a mode; underlined: second. Medians are over the sequences that did not "
           "fail; (k/N) marks one over k of N (not ranked).";
  return t;
}

Table runtimeTable(const std::vector<RunRecord>& rows, const Layout& l) {
  Table t;
  t.title = "Runtime per stage [ms per frame, mean over the runs that did not fail] and whole-process frames/s";
  t.header = {"configuration", "mode", "extraction", "tracking / matching", "front-end", "estimator", "loop", "frames/s"};
  t.group_header.assign(t.header.size(), "");
  for (const auto& m : l.modes)
    for (const auto& c : l.configurations) {
      std::map<std::string, std::vector<double>> v;
      for (const auto& r : rows) {
        if (r.mode != m || r.label != c || r.failed) continue;  // a crashed or cut-short run's times are not its speed
        for (const char* s : {"extract", "track", "frontend", "estimator", "loop"})
          if (r.stages.contains(s) && r.stages[s].contains("mean") && r.stages[s]["mean"].is_number())
            v[s].push_back(r.stages[s]["mean"].get<double>());
        if (std::isfinite(r.fps)) v["fps"].push_back(r.fps);
      }
      if (v.empty()) continue;
      std::vector<Table::Entry> row{{c}, {m}};
      for (const char* s : {"extract", "track", "frontend", "estimator", "loop", "fps"}) {
        const Stats st = stats(v[s]);
        row.push_back({std::isfinite(st.mean) ? fmt::format("{:.1f}", st.mean) : "-"});
      }
      t.rows.push_back(std::move(row));
    }
  t.note = "front-end = extraction + tracking / matching (+ stereo association and verification).";
  return t;
}

Table machineTable(const std::vector<RunRecord>& rows, const Layout& l) {
  Table t;
  t.title = "Frames/s per platform (CPU, cores; whole process, mean over the runs that did not fail)";
  t.header = {"machine"};
  t.group_header = {""};
  std::vector<std::pair<std::string, std::string>> columns;
  for (const auto& m : l.modes)
    for (const auto& c : l.configurations) {
      columns.emplace_back(m, c);
      t.header.push_back(c);
      t.group_header.push_back(m);
    }
  // By CPU and cores, not host: the nodes of a cluster are one platform.
  const auto platform = [](const std::string& machine) {
    const auto bar = machine.find(" | ");
    return bar == std::string::npos ? machine : machine.substr(bar + 3);
  };
  std::vector<std::string> machines;
  for (const auto& r : rows) addUnique(machines, platform(r.machine));
  for (const auto& machine : machines) {
    std::vector<Table::Entry> row{{machine}};
    for (const auto& [m, c] : columns) {
      std::vector<double> v;
      for (const auto& r : rows)
        if (platform(r.machine) == machine && r.mode == m && r.label == c && !r.failed && std::isfinite(r.fps))
          v.push_back(r.fps);
      row.push_back({v.empty() ? "-" : fmt::format("{:.1f}", stats(v).mean)});
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

/// The axis table: per axis value, per front-end and mode, the median over sequences of the mean ATE.
Table axisTable(const std::vector<RunRecord>& rows, const Layout& l, const ReportOptions& o, double scale,
                int precision) {
  Table t;
  t.title = fmt::format("Axes (ablation): median over sequences of the mean odometry ATE [{}]; × = failed on a sequence",
                        o.unit);
  t.header = {"axis values"};
  t.group_header = {""};
  std::vector<std::string> axes, bases;  // axis JSON, configuration without axes
  std::map<std::string, std::string> base_of;
  for (const auto& r : rows) {
    if (r.axes.empty() || r.axes == "{}") continue;
    addUnique(axes, r.axes);
    std::string base = r.frontend + (r.loop != "none" ? " " + r.loop : "");
    base_of[r.label] = base;
    addUnique(bases, base);
  }
  if (axes.empty()) return t;
  std::vector<std::pair<std::string, std::string>> columns;
  for (const auto& m : l.modes)
    for (const auto& b : bases) {
      columns.emplace_back(m, b);
      t.header.push_back(b);
      t.group_header.push_back(m);
    }
  for (const auto& a : axes) {
    const nlohmann::json j = nlohmann::json::parse(a, nullptr, false);
    std::string label;
    if (j.is_object())
      for (const auto& [k, v] : j.items()) label += (label.empty() ? "" : ", ") + k + "=" + v.get<std::string>();
    std::vector<Table::Entry> row{{label}};
    for (const auto& [m, b] : columns) {
      std::map<std::string, std::vector<double>> per_dataset;
      bool failure = false, any = false;
      for (const auto& r : rows) {
        if (r.axes != a || r.mode != m || base_of[r.label] != b) continue;
        any = true;
        if (r.failed) failure = true;
        else if (std::isfinite(r.ate_odom_m)) per_dataset[r.dataset].push_back(r.ate_odom_m);
      }
      std::vector<double> means;
      for (const auto& [d, v] : per_dataset) means.push_back(stats(v).mean);
      Table::Entry e;
      e.failure = any && failure;
      e.text = !any || means.empty() ? "-" : fmt::format("{:.{}f}", median(means) * scale, precision);
      row.push_back(e);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

std::string csv(const std::vector<Cell>& cells, double scale) {
  std::string out =
      "dataset,group,mode,configuration,runs,failed,ate_odom_mean,ate_odom_std,loop_failed,ate_loop_mean,ate_loop_std,"
      "rpe_trans_mean_m,fps_mean\n";
  const auto num = [scale](double v, bool scaled) {
    return std::isfinite(v) ? fmt::format("{:.6g}", scaled ? v * scale : v) : std::string();
  };
  const auto quote = [](const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (const char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  for (const auto& c : cells)
    out += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{}\n", quote(c.dataset), quote(c.group), c.mode,
                       quote(c.configuration), c.runs, c.failed, num(c.ate_mean, true), num(c.ate_std, true),
                       c.loop_failed, num(c.ate_loop_mean, true), num(c.ate_loop_std, true), num(c.rpe_mean, false),
                       num(c.fps_mean, false));
  return out;
}

}  // namespace

std::vector<RunRecord> distinctLabels(std::vector<RunRecord> rows) {
  std::map<std::string, std::set<std::string>> hashes;  // label (per mode) -> configuration hashes
  std::map<std::string, std::vector<std::string>> datasets;  // name -> identities, in order
  const auto identity = [](const RunRecord& r) {
    return fmt::format("{}|{}|{}|{}|{}", r.dataset_path, r.ground_truth, r.gt_format, r.align, r.max_diff_s);
  };
  for (const auto& r : rows) {
    hashes[r.mode + "|" + r.label].insert(r.config_hash);
    addUnique(datasets[r.dataset], identity(r));
  }
  for (auto& r : rows) {
    if (hashes[r.mode + "|" + r.label].size() > 1) r.label += " #" + r.config_hash.substr(0, 6);
    const auto& ids = datasets[r.dataset];
    if (ids.size() > 1)
      r.dataset += fmt::format(" #{}", std::find(ids.begin(), ids.end(), identity(r)) - ids.begin() + 1);
  }
  return rows;
}

std::vector<Cell> aggregate(const std::vector<RunRecord>& rows) {
  std::vector<Cell> cells;
  std::map<std::tuple<std::string, std::string, std::string>, std::size_t> index;
  std::vector<std::vector<const RunRecord*>> members;
  for (const auto& r : rows) {
    const auto key = std::make_tuple(r.dataset, r.mode, r.label);
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, cells.size()).first;
      Cell c;
      c.dataset = r.dataset;
      c.group = r.dataset_group;
      c.mode = r.mode;
      c.configuration = r.label;
      cells.push_back(c);
      members.emplace_back();
    }
    members[it->second].push_back(&r);
  }
  for (std::size_t k = 0; k < cells.size(); ++k) {
    Cell& c = cells[k];
    std::vector<double> ate, loop, rpe, fps;
    bool has_loop = false;
    for (const RunRecord* r : members[k]) {
      ++c.runs;
      has_loop = has_loop || r->loop != "none";
      if (r->failed) {
        ++c.failed;
        if (r->loop != "none") ++c.loop_failed;
        continue;
      }
      if (std::isfinite(r->ate_odom_m)) ate.push_back(r->ate_odom_m);
      if (r->loop != "none") {
        if (!r->loop_failure.empty() || !std::isfinite(r->ate_loop_m)) ++c.loop_failed;
        else loop.push_back(r->ate_loop_m);
      }
      if (std::isfinite(r->rpe_trans_m)) rpe.push_back(r->rpe_trans_m);
      if (std::isfinite(r->fps)) fps.push_back(r->fps);
    }
    const Stats a = stats(ate), b = stats(loop);
    c.ate_mean = a.mean;
    c.ate_std = a.std;
    if (has_loop) {
      c.ate_loop_mean = b.mean;
      c.ate_loop_std = b.std;
    }
    c.rpe_mean = stats(rpe).mean;
    c.fps_mean = stats(fps).mean;
  }
  return cells;
}

std::string renderReport(const std::vector<RunRecord>& given, const ReportOptions& o) {
  const std::vector<RunRecord> rows = distinctLabels(given);
  const std::map<std::string, std::pair<double, int>> units{{"m", {1.0, 3}}, {"cm", {100.0, 2}}, {"mm", {1000.0, 1}}};
  const auto unit = units.find(o.unit);
  if (unit == units.end()) throw InputError("must be m, cm or mm", {"", 0, "--unit"});
  const double scale = unit->second.first;
  const int precision = o.precision >= 0 ? o.precision : unit->second.second;
  if (o.format != "markdown" && o.format != "latex" && o.format != "csv")
    throw InputError("must be markdown, latex or csv", {"", 0, "--format"});
  const std::vector<Cell> cells = aggregate(rows);
  if (o.format == "csv") return csv(cells, scale);
  const Layout l = layout(cells);
  std::vector<Table> tables;
  tables.push_back(accuracyTable(l, false, o, scale, precision));
  bool any_loop = false;
  for (const auto& c : cells) any_loop = any_loop || c.hasLoop();
  if (any_loop) tables.push_back(accuracyTable(l, true, o, scale, precision));
  if (Table a = axisTable(rows, l, o, scale, precision); !a.rows.empty()) tables.push_back(std::move(a));
  tables.push_back(runtimeTable(rows, l));
  tables.push_back(machineTable(rows, l));
  // The failures, with their reasons.
  Table f;
  f.title = "Failed runs";
  f.header = {"sequence", "mode", "configuration", "repeat", "reason"};
  f.group_header.assign(f.header.size(), "");
  for (const auto& r : rows)
    if (r.failed || !r.loop_failure.empty())
      f.rows.push_back({{r.dataset}, {r.mode}, {r.label}, {std::to_string(r.repeat)},
                        {r.failed ? r.failure_reason : "loop-closed: " + r.loop_failure}});
  if (!f.rows.empty()) tables.push_back(std::move(f));
  std::string out;
  if (o.format == "latex" && o.standalone)
    out += "\\documentclass{article}\n\\usepackage[T1]{fontenc}\n\\usepackage[utf8]{inputenc}\n\\usepackage[margin=1.5cm,landscape]{geometry}\n"
           "\\begin{document}\n";
  if (o.format == "markdown")
    out += fmt::format("# Sweep results: {} runs, {} configurations x {} sequences x {} modes\n\n", rows.size(),
                       l.configurations.size(), l.datasets.size(), l.modes.size());
  for (const auto& t : tables) {
    if (t.rows.empty()) continue;
    out += o.format == "latex" ? renderLatex(t) : renderMarkdown(t);
  }
  if (o.format == "latex" && o.standalone) out += "\\end{document}\n";
  return out;
}

}  // namespace dlvins::bench
