// broad.cpp - BROAD trial helpers.
#include "common/broad.hpp"

#include <algorithm>
#include <cstdlib>
#include <dirent.h>

namespace om {

std::vector<std::string> broad_files()
{
    const char *sh = std::getenv("OM_SHARED");
    std::string dir = std::string(sh ? sh : "../shared") + "/data/broad";
    std::vector<std::string> v;
    if (DIR *d = opendir(dir.c_str())) {
        while (dirent *e = readdir(d)) {
            std::string n = e->d_name;
            if (n.size() > 4 && n.substr(n.size() - 4) == ".csv") v.push_back(dir + "/" + n);
        }
        closedir(d);
    }
    std::sort(v.begin(), v.end());
    return v;
}

Scores run_and_score(const std::string &name, const Log &log, FilterOptions opts, std::string &err,
                     const std::string &mag_lag)
{
    opts.frame = OM_FRAME_ENU;
    if (!log.has_mag_cols) opts.use_mag = false;
    std::unique_ptr<Filter> f = make_pipeline(name, opts, mag_lag, err);
    if (!f) return Scores();
    std::vector<om_quat> est;
    run_filter(*f, log.samples, est);
    return score(log, est, OM_FRAME_ENU, OM_FRAME_ENU);
}

}  // namespace om
