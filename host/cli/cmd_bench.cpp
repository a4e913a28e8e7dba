// cmd_bench.cpp - `openmotion bench`: time filter updates on a log held in memory.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include "cli/cli.hpp"
#include "common/log.hpp"

namespace {

const char *HELP =
    "usage: openmotion bench --filter F|F1,F2,...|all --in LOG.csv [--passes N] [--no-mag] [--param ...]\n\n"
    "Loads the log into memory, then times only the filter's update calls over all samples,\n"
    "for N passes (default 7; a fresh filter each pass, construction not timed). The last\n"
    "line is `F <median ns> ns/update`. With --filter all every registered filter is timed\n"
    "in the same run, passes interleaved, and a table gives each one's median, its ratio to\n"
    "the textbook Mahony yardstick (mahony-textbook) and the paper's Table 2 figure; a\n"
    "comma-separated list (e.g. mahony-textbook,cgo) does the same for those filters.\n"
    "Environment: OM_BENCH_MIN=1 also prints `min F <ns>` (fastest pass) per filter.\n"
    "On a shared machine, `chrt -f 50 taskset -c 1 openmotion bench ...` keeps other\n"
    "processes off the timed core.\n";

const std::map<std::string, double> PAPER_US = {
    {"cgo", 7.88}, {"mekf", 112.0}, {"usque", 163.0}, {"pf", 45000.0}, {"request", 191.0}};

volatile double g_sink;

bool time_pass(const om::FilterCli &fc, const std::string &name, const om::Log &log, double &ns, std::string &err)
{
    om::FilterCli c = fc;
    c.filter = name;
    c.mag_lag = "off"; /* the filter's own update only (Table 2) */
    auto f = c.make(err);
    if (!f) return false;
    double acc = 0;
    auto t0 = std::chrono::steady_clock::now();
    for (const auto &s : log.samples) {
        (void)f->update(s);
    }
    auto t1 = std::chrono::steady_clock::now();
    om_quat q = f->quat();
    acc += static_cast<double>(q.w);
    g_sink = acc;
    ns = std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(log.size());
    return true;
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int cmd_bench(int argc, char **argv)
{
    om::Args a(argc, argv, "bench");
    om::FilterCli fc;
    std::string in;
    long passes = 7;
    while (a.next()) {
        int r = fc.parse(a);
        if (r < 0) return 2;
        if (r > 0) continue;
        if (a.is("--help") || a.is("-h")) {
            std::fputs(HELP, stdout);
            return 0;
        } else if (a.is("--in")) {
            if (!a.value(in)) return 2;
        } else if (a.is("--passes")) {
            if (!a.value_long(passes)) return 2;
        } else {
            return a.fail_unknown();
        }
    }
    if (in.empty() || passes < 1) {
        std::fprintf(stderr, "openmotion bench: --in is required and --passes must be >= 1\n");
        return 2;
    }
    om::Log log;
    std::string err;
    if (!om::read_log(in, log, err)) {
        std::fprintf(stderr, "openmotion bench: %s\n", err.c_str());
        return 1;
    }
    if (!log.has_mag_cols) fc.opts.use_mag = false;
    std::vector<std::string> names;
    if (fc.filter == "all") {
        for (const auto &f : om::all_filters()) names.push_back(f.name);
    } else {
        /* a comma-separated list times those filters, interleaved, in one run */
        std::string::size_type p0 = 0, p1;
        while ((p1 = fc.filter.find(',', p0)) != std::string::npos) {
            names.push_back(fc.filter.substr(p0, p1 - p0));
            p0 = p1 + 1;
        }
        names.push_back(fc.filter.substr(p0));
    }
    std::map<std::string, std::vector<double>> t;
    for (long p = 0; p < passes; p++) {
        for (const auto &n : names) {
            double ns;
            if (!time_pass(fc, n, log, ns, err)) {
                std::fprintf(stderr, "openmotion bench: %s: %s\n", n.c_str(), err.c_str());
                return 2;
            }
            t[n].push_back(ns);
        }
        std::fprintf(stderr, "bench: pass %ld/%ld\r", p + 1, passes);
    }
    std::fprintf(stderr, "\n");
    if (names.size() > 1) {
        double y = t.count("mahony-textbook") ? median(t["mahony-textbook"]) : std::nan("");
        std::printf("%zu samples (%s), %ld passes, %s\n", log.size(), fc.opts.use_mag ? "9D" : "6D", passes,
                    in.c_str());
        std::printf("%-16s %12s %10s %14s %12s\n", "method", "median ns", "x Mahony", "paper Table 2", "paper/ours");
        for (const auto &n : names) {
            double m = median(t[n]);
            auto it = PAPER_US.find(n);
            if (it != PAPER_US.end())
                std::printf("%-16s %12.1f %10.2f %11.2f us %12.0f\n", n.c_str(), m, m / y, it->second,
                            it->second * 1000.0 / m);
            else
                std::printf("%-16s %12.1f %10.2f %14s %12s\n", n.c_str(), m, m / y, "-", "-");
        }
    }
    if (std::getenv("OM_BENCH_MIN"))
        for (const auto &n : names)
            std::printf("min %s %.1f\n", n.c_str(), *std::min_element(t[n].begin(), t[n].end()));
    for (const auto &n : names) std::printf("%s %.1f ns/update\n", n.c_str(), median(t[n]));
    return 0;
}

}  // namespace

OM_REGISTER_COMMAND("bench", "time filter updates (median ns/update), Table 2", cmd_bench);
