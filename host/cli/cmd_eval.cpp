// cmd_eval.cpp - `openmotion eval`: BROAD metrics and the paper's eps-bar of an estimate.
#include "cli/cli.hpp"
#include "common/log.hpp"
#include "common/score.hpp"

namespace {

const char *HELP =
    "usage: openmotion eval --in LOG_WITH_REF.csv --est OUT.csv [options]\n\n"
    "Scores a `fuse` output (quat, matrix or euler) against the log's ref_qw..ref_qz columns\n"
    "over the rows with moving = 1 (all rows without a moving column), skipping nan refs.\n"
    "Prints, one per line: rows, total_rmse_deg, heading_rmse_deg, inclination_rmse_deg\n"
    "(BROAD's metrics), paper_eps_mean (eqs. 20-23, rad) and max_total_deg.\n\n"
    "options:\n"
    "  --frame auto|ned|enu   earth frame of the estimate (default auto: the one whose\n"
    "                         inclination agrees with the reference)\n"
    "  --ref-frame enu|ned    earth frame of the reference columns (default enu, as BROAD)\n"
    "  --skip-s S             ignore the first S seconds (convergence)\n";

int cmd_eval(int argc, char **argv)
{
    om::Args a(argc, argv, "eval");
    std::string in, est, fr = "auto", rfr = "enu";
    double skip_s = 0;
    while (a.next()) {
        if (a.is("--help") || a.is("-h")) {
            std::fputs(HELP, stdout);
            return 0;
        } else if (a.is("--in")) {
            if (!a.value(in)) return 2;
        } else if (a.is("--est")) {
            if (!a.value(est)) return 2;
        } else if (a.is("--frame")) {
            if (!a.value(fr)) return 2;
        } else if (a.is("--ref-frame")) {
            if (!a.value(rfr)) return 2;
        } else if (a.is("--skip-s")) {
            if (!a.value_double(skip_s)) return 2;
        } else {
            return a.fail_unknown();
        }
    }
    if (in.empty() || est.empty()) {
        std::fprintf(stderr, "openmotion eval: --in and --est are required (see --help)\n");
        return 2;
    }
    if ((fr != "auto" && fr != "ned" && fr != "enu") || (rfr != "ned" && rfr != "enu")) {
        std::fprintf(stderr, "openmotion eval: frames are ned or enu (or auto for --frame)\n");
        return 2;
    }
    om::Log log;
    std::string err;
    if (!om::read_log(in, log, err)) {
        std::fprintf(stderr, "openmotion eval: %s\n", err.c_str());
        return 1;
    }
    if (!log.has_ref_cols) {
        std::fprintf(stderr, "openmotion eval: %s: no ref_qw,ref_qx,ref_qy,ref_qz columns\n", in.c_str());
        return 1;
    }
    std::vector<double> t;
    std::vector<om_quat> q;
    if (!om::read_estimate(est, t, q, err)) {
        std::fprintf(stderr, "openmotion eval: %s\n", err.c_str());
        return 1;
    }
    if (q.size() != log.size()) {
        std::fprintf(stderr, "openmotion eval: %s has %zu rows but %s has %zu: not the same run\n", est.c_str(),
                     q.size(), in.c_str(), log.size());
        return 1;
    }
    om_frame rf = rfr == "enu" ? OM_FRAME_ENU : OM_FRAME_NED;
    om_frame ef = fr == "auto" ? om::guess_frame(log, q, rf) : (fr == "enu" ? OM_FRAME_ENU : OM_FRAME_NED);
    if (fr == "auto") std::fprintf(stderr, "eval: estimate frame %s (auto)\n", ef == OM_FRAME_ENU ? "enu" : "ned");
    size_t skip = 0;
    while (skip < log.size() && log.t[skip] - log.t[0] < skip_s) skip++;
    om::Scores s = om::score(log, q, ef, rf, skip);
    if (s.rows == 0) {
        std::fprintf(stderr, "openmotion eval: no rows to score (no moving rows with a valid reference)\n");
        return 1;
    }
    std::printf("rows %ld\ntotal_rmse_deg %.4f\nheading_rmse_deg %.4f\ninclination_rmse_deg %.4f\n"
                "paper_eps_mean %.6f\nmax_total_deg %.4f\n",
                s.rows, s.total_deg, s.heading_deg, s.inclination_deg, s.paper_eps_mean, s.max_total_deg);
    return 0;
}

}  // namespace

OM_REGISTER_COMMAND("eval", "score an estimate against the log's reference (BROAD + paper)", cmd_eval);
