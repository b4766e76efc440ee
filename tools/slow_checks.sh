#!/usr/bin/env bash
# The slow physics checks, in the release build: the lid-driven cavity at
# Re = 1000 against Ghia et al. and a spectral solution, the rod's large
# deflections against an independent elastica solution, the convergence
# tables (docs/convergence.md), the tracer limit of slot passage, and the
# convergence, energy and model-agreement checks of inertia, the rod, the
# slot grid, OpenFOAM's field, and the tracer, the Stokes limit and the
# period mean of the pulse solved in time.
# They are tests of the suite; the CI run (the `ci` test preset, under ASan
# and UBSan, CMakePresets.json) leaves them out, because under the
# sanitizers they took a third of the test time for arithmetic the release
# build checks in about a minute, on code paths that cheaper tests run
# under the sanitizers. The main job runs them here.
#   tools/slow_checks.sh [BUILD_DIR]     (default build/release)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build/release}
[ -f "$build/CTestTestfile.cmake" ] || { echo "slow_checks: no build in $build (cmake --workflow --preset release)" >&2; exit 2; }
# The same names as the ci test preset's exclude filter.
ctest --test-dir "$build" --output-on-failure -j2 --no-tests=error \
  -R '^(FlowSolver\.LidDrivenCavityMatchesGhiaAndSpectralAtRe1000|RodLargeDeflection\.SteadyShapesMatchAnIndependentElasticaSolution|convergence_tables|passage\.tracer_limit|UnsteadyPulse\.ATracerLikeFibreMovesByTheIntegralOfTheLocalVelocity|UnsteadyPulse\.TendsToTheStokesSuperpositionAsTheReynoldsNumberFalls|UnsteadyPulse\.UnsteadyStokesFlowHasTheSteadyFieldAsItsMean|Inertia\.ConvergesToTheInertialessTrajectoryLinearlyInTheStokesNumber|Inertia\.ASettledStartDoesNotSetTheBendingModesRinging|Inertia\.ModalAndRodModelsAgreeAtSmallDeflection|Inertia\.HeavyFibreDriftsOutwardAsTheLeadingOrderCorrectionSays|Inertia\.PowerBalanceWithKineticEnergy|RodSmallDeflection\.AgreesWithTheConvergedModalModelToSecondOrder|RodPowerBalance\.ElasticEnergyChangeEqualsFluidPowerMinusDissipation|OpenFoamSample\.ReynoldsHundredAgreesWithTheBuiltInSolver|SlotFlow\.GridConvergesNearTheSlot)$'
