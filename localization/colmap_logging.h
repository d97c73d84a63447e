// How COLMAP's (and Ceres') glog output reaches the user of a cgmatch process.
//
// COLMAP validates its inputs with glog CHECKs, and a failed CHECK aborts the process
// (exit 134, a stack trace). cgmatch validates what it hands to COLMAP, so a CHECK that
// still fails is a bug or an input the validation missed; either way the user gets the
// usual one line — "cgmatch: error: <what COLMAP checked> (<file>:<line>)" — and exit code
// 1. Nothing is lost: the database writes around COLMAP calls are transactions, so an
// exit inside one leaves the last committed state, which --resume continues from.
#pragma once

namespace cgmatch {

// Initializes glog for the process (no log files; COLMAP's warnings and errors go to
// stderr as one line each) and turns a failed CHECK or LOG(FATAL) into the one-line error
// above. Idempotent.
void InstallColmapLogging();

}  // namespace cgmatch
