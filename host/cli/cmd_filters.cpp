// cmd_filters.cpp - `openmotion filters`: list the estimators and their --param names.
#include "cli/cli.hpp"

namespace {

int cmd_filters(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    for (const auto &f : om::all_filters()) {
        std::printf("%s: %s\n", f.name.c_str(), f.help.c_str());
        if (!f.param_help.empty()) std::printf("  parameters (--param NAME=VALUE), defaults:\n%s", f.param_help.c_str());
    }
    return 0;
}

}  // namespace

OM_REGISTER_COMMAND("filters", "list the filters and their parameters", cmd_filters);
