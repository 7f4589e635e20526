// planet-tile verify: completeness, decoding, seams and manifest of a
// pyramid; exits 1 on any fault.
#include <cstdio>
#include <memory>
#include <string>

#include "cli_util.h"
#include "planet/pyramid.h"

namespace planet::cli {
namespace {

struct VerifyOptions {
  std::string pyramid;
};

int RunVerify(const VerifyOptions& o) {
  const std::unique_ptr<TileStore> store = TileStore::Open(o.pyramid);
  const std::vector<VerifyFault> faults = VerifyPyramid(*store);
  for (const VerifyFault& f : faults) std::printf("fault: %s\n", f.message.c_str());
  if (!faults.empty()) {
    std::fprintf(stderr, "planet-tile: error: pyramid '%s' has %zu%s fault(s)\n",
                 o.pyramid.c_str(), faults.size(), faults.size() >= 100 ? " or more" : "");
    return 1;
  }
  std::printf("ok: %s: %llu tiles complete, decoded, seams match, manifest consistent\n",
              o.pyramid.c_str(), static_cast<unsigned long long>(store->manifest().total_tiles()));
  return 0;
}

}  // namespace

void AddVerifyCommand(CLI::App& app, Runner& run) {
  auto o = std::make_shared<VerifyOptions>();
  CLI::App* cmd = app.add_subcommand(
      "verify",
      "Check a pyramid: every tile present and decodable, borders equal to the neighbours' "
      "samples, manifest consistent; exit status 1 on any fault");
  cmd->add_option("pyramid", o->pyramid, "Pyramid directory or archive")->required();
  cmd->callback([&run, o] { run = [o] { return RunVerify(*o); }; });
}

}  // namespace planet::cli
