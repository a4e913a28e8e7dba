// main.cpp - `openmotion` entry point: dispatches to the registered commands.
#include <cstdio>
#include <cstring>

#include "cli/cli.hpp"

static void usage(FILE *f)
{
    std::fprintf(f,
                 "usage: openmotion COMMAND [options]   (openmotion COMMAND --help for each)\n\n"
                 "OpenMotion: real-time attitude estimation from IMU data.\n\ncommands:\n");
    for (const auto &c : om::all_commands()) std::fprintf(f, "  %-10s %s\n", c.name, c.summary);
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    if (!std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
        usage(stdout);
        return 0;
    }
    for (const auto &c : om::all_commands())
        if (!std::strcmp(argv[1], c.name)) return c.run(argc - 1, argv + 1);
    std::fprintf(stderr, "openmotion: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return 2;
}
