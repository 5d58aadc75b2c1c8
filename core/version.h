// The program's version: "caustic 0.9.0 (git 7501a30c2e)", the project version and the git
// commit the binary was built from ("-dirty" when the work tree had changes), written at build
// time by cmake/version.cmake. Printed by `caustic --version` and stored in every output's
// metadata.
#pragma once

namespace caustic {

const char* version_string();

}  // namespace caustic
