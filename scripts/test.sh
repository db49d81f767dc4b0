#!/usr/bin/env bash
# The whole test suite: installs, builds (Release), runs every test with ctest, then rebuilds
# the tests with AddressSanitizer and UndefinedBehaviorSanitizer and runs them again, all but
# the longest end-to-end cases (learning a model from a corpus; tracking a rendered walk from
# masks, with bad input, from frames as live, with the physics refinement; finding a walker in
# mid-stride: 30–80 s each in Release, over ten minutes each under the sanitizers); their code
# runs under the sanitizers in the smaller learning, scan-fit, pose-fitter, body-fitter, refiner
# and gradient tests.
#   Usage: scripts/test.sh [--no-sanitizers]
set -euo pipefail
cd "$(dirname "$0")/.."

jobs=$(nproc)
scripts/setup.sh
(cd build && ctest --output-on-failure -j "$jobs")

if [ "${1:-}" != "--no-sanitizers" ]; then
  echo "test: sanitizer build (ASan + UBSan) in build-sanitize"
  BUILD_DIR=build-sanitize scripts/setup.sh -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DMOCAP_SANITIZE=ON -DMOCAP_BUILD_BENCHMARKS=OFF
  (cd build-sanitize && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest --output-on-failure -j "$jobs" \
    -E "LearnedModelBeatsItsStartAndFitsHeldOutSubjects|FollowsARenderedWalkFromTheSilhouettesAlone|SurvivesAndRecordsEachProblem|TracksCamerasFromTheirFramesWithTheEmptySceneFirst|TracksWithThePhysicsRefinement|FindsAWalkerInMidStrideFacingTheWayTheyWalk")
fi
