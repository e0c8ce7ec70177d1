// dlvins: one CLI, a file per subcommand.
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "common.h"
#include "dlvins/core/error.h"

int main(int argc, char** argv) {
  CLI::App app{
      "dlvins: visual-inertial odometry with interchangeable learned front-ends.\n"
      "Run `dlvins <command> --help` for a command's options."};
  app.set_version_flag("--version", "dlvins 0.1.0");
  app.require_subcommand(1);
  dlvins::app::registerRun(app);
  dlvins::app::registerEval(app);
  dlvins::app::registerPlot(app);
  dlvins::app::registerSimulate(app);
  dlvins::app::registerDemo(app);
  dlvins::app::registerModels(app);
  dlvins::app::registerExtract(app);
  dlvins::app::registerMatch(app);
  dlvins::app::registerBench(app);
  dlvins::app::registerVocab(app);
  dlvins::app::registerBag(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const dlvins::app::ExitStatus& e) {
    return e.code;
  } catch (const dlvins::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
