#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "files.h"
#include "lmm/model.h"

namespace lmm::tools {

// Each returns the process exit code: 0 success, 1 failure of the work, 2 bad usage.
int command_info(const std::vector<std::string>& args);
int command_verify(const std::vector<std::string>& args);
int command_compare(const std::vector<std::string>& args);
int command_decompress(const std::vector<std::string>& args);
int command_import_holden(const std::vector<std::string>& args);
int command_eval(const std::vector<std::string>& args);
int command_play(const std::vector<std::string>& args);

// True when args has "--help" or "-h".
bool wants_help(const std::vector<std::string>& args);

// "compressor", "decompressor", "stepper" or "projector" (network_role_name's names); false otherwise.
bool parse_network_role(const std::string& name, NetworkRole* role);

// The model at `path`, or nothing after printing "lmm COMMAND: why" to stderr.
std::optional<Model> load_model(const char* command, const std::string& path);

}  // namespace lmm::tools
