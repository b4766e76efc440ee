find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(fibreflow_unit_tests
  test_static_deflection.cpp
  test_physics.cpp
  test_flows.cpp
  test_numerics.cpp
  test_case_file.cpp
  test_output.cpp
  test_flow_solver.cpp
  test_periodic_flow.cpp
  test_imported_series.cpp
  test_slot_flow.cpp
  test_contact.cpp
  test_passage.cpp
  test_population.cpp
  test_scenario.cpp
  test_openfoam_sample.cpp
  test_rod.cpp
  test_inertia.cpp
  test_contracts.cpp
  test_input_errors.cpp
  test_pulse.cpp
  test_unsteady_pulse.cpp
)
target_link_libraries(fibreflow_unit_tests PRIVATE fibreflow::core GTest::gtest_main
                      fibreflow_warnings fibreflow_sanitizers)
target_compile_definitions(fibreflow_unit_tests PRIVATE
                           FIBREFLOW_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
separate_arguments(fibreflow_test_options UNIX_COMMAND "${FIBREFLOW_TEST_COMPILE_OPTIONS}")
target_compile_options(fibreflow_unit_tests PRIVATE ${fibreflow_test_options})
gtest_discover_tests(fibreflow_unit_tests DISCOVERY_TIMEOUT 60)

# ---- command line: exit statuses and messages (docs/cli.md) ----------------
set(expect ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect.sh)
set(data ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(examples ${PROJECT_SOURCE_DIR}/examples)
set(work ${CMAKE_CURRENT_BINARY_DIR}/cli-work)
function(cli_test name status pattern)
  add_test(NAME cli.${name}
           COMMAND ${expect} ${status} ${pattern} ${work}/${name} -- $<TARGET_FILE:fibreflow> ${ARGN})
endfunction()

cli_test(version 0 "^fibreflow ${PROJECT_VERSION}$" --version)
cli_test(help 0 "run.*Run a case file" --help)
cli_test(no_command 1 "subcommand" )
cli_test(missing_file 2 "no_such.toml: case file not found" run no_such.toml)
cli_test(unknown_key 2 "unknown_key.toml:5: \\[fibre\\] modez: unknown key" run ${data}/unknown_key.toml)
cli_test(malformed 2 "malformed.toml:3:[0-9]+: TOML syntax error" run ${data}/malformed.toml)
cli_test(non_physical 2 "negative_stiffness.toml:4: \\[fibre\\] bending_stiffness: must be positive"
         run ${data}/negative_stiffness.toml)
cli_test(numerical_failure 3 "numerical failure at t = .* more than 50 steps"
         run ${data}/step_budget.toml -q)
cli_test(unwritable_output 4 "cannot create output folder"
         run ${examples}/shear_rigid_straight.toml -o /proc/fibreflow-cannot-write-here)
# 'run' watches every wall: from 0.2 mm the straight kraft fibre first
# grazes the slotted wall upstream of the slot (hfcrit watches only the
# deciding walls, by the thesis's first-contact rule).
cli_test(probe 0 "3 points of 'shear_rigid_straight'" probe ${examples}/shear_rigid_straight.toml
         --points ${data}/probe_points.csv -o probe.csv)
cli_test(probe_bad_points 2 "unknown_key.toml:1: no column 'x'" probe
         ${examples}/shear_rigid_straight.toml --points ${data}/unknown_key.toml -o probe.csv)
cli_test(probe_hex_point 2 "probe_points_hex.csv:3: column 'x' is not a finite number: '0x10'" probe
         ${examples}/shear_rigid_straight.toml --points ${data}/probe_points_hex.csv -o probe.csv)
cli_test(slot_run_reports_contact 0 "contact outcome: other-wall" run ${data}/slot_coarse.toml -o out)
cli_test(slot_start_inside_wall 2 "the fibre starts touching or inside the channel-upstream-wall"
         run ${data}/slot_inside_wall.toml)
cli_test(hfcrit_finds_height 0 "H_fcrit = 0\\.2[0-9]+ mm" hfcrit ${data}/slot_coarse.toml --tolerance 5e-6)
cli_test(hfcrit_bad_bracket 2 "enters the slot from none of the" hfcrit ${data}/slot_coarse.toml
         --low 0.5e-3 --high 0.9e-3)
cli_test(gridded_leaves_its_grid 0 "contact outcome: left-domain through x-max at t = 0.013" run ${data}/gridded_leaves.toml)
cli_test(gridded_truncated 2 "truncated_field.vtk:6: the file is too short for a 3 x 3 grid" run ${data}/gridded_bad.toml)
cli_test(check_prints_resolved_case 0 "\"normal_resistance\"" check ${examples}/shear_rigid_straight.toml)
# check refuses what run would refuse before its first step (found by a
# probe: it passed a fibre starting inside a wall and a truncated field).
cli_test(check_start_inside_a_wall 2 "starts touching or inside the channel-upstream-wall"
         check ${data}/slot_inside_wall.toml)
cli_test(check_truncated_field 2 "truncated_field.vtk:6: the file is too short for a 3 x 3 grid"
         check ${data}/gridded_bad.toml)
cli_test(run_example 0 "completed 'shear_rigid_straight' with cash-karp54"
         run ${examples}/shear_rigid_straight.toml -o out)
# The rod model from the command line: its keys refused for the modal model,
# its own checks, a traced rest shape (file:line on a bad row), and the
# continued rule over the slot.
cli_test(rod_keys_need_rod 2 "kink_positions: the modal model holds only a circular arc: set model = \"rod\""
         run ${data}/rod_modal_kink.toml)
cli_test(rod_odd_segments 2 "rod_odd_segments.toml:3: \\[fibre\\] segments: must be even"
         run ${data}/rod_odd_segments.toml)
cli_test(rod_traced_bad_row 2 "rod_traced_bad.csv:4: expected 'x,y'" run ${data}/rod_traced_bad.toml)
cli_test(rod_traced_runs 0 "completed 'rod_traced'" run ${data}/rod_traced.toml -o out)
cli_test(rod_traced_in_huge_units 0 "completed 'rod_traced_huge'" run ${data}/rod_traced_huge.toml -o out)
cli_test(rod_traced_in_tiny_units 0 "completed 'rod_traced_tiny'" run ${data}/rod_traced_tiny.toml -o out)
cli_test(rod_traced_file_named 2 "rod_traced_bad.toml:[0-9]+: \\[fibre\\] rest_shape_file: .*rod_traced_bad.csv:4:" run ${data}/rod_traced_bad.toml)
cli_test(gridded_csv_bom_and_comments 0 "contact outcome: left-domain through x-max" run ${data}/gridded_bom.toml -o out)
cli_test(sweep_value_line 2 "point 4 \\(fibre.arc_angle_deg = 300 at .*sweep_bad_value.toml:29" check ${data}/sweep_bad_value.toml)
cli_test(rod_kinked_by_centre 2 "rod_kinked_centre.toml:13: \\[initial\\] centre_of_curvature/theta_deg place a circular arc" check ${data}/rod_kinked_centre.toml)
cli_test(reference_needs_start_height 1 "--reference requires --start-height" run ${data}/gridded_leaves.toml --reference lowest)
cli_test(rod_kinked_slot_continued 0 "contact outcome: passes" run ${data}/rod_kinked_slot.toml -o out)
cli_test(rod_population 0 "48 fibres" population ${data}/rod_population.toml -o out --threads 2)

# Fibre inertia: its keys checked, and populations, sweeps, runs and hfcrit
# with mass (tests/cli/inertia.sh).
cli_test(inertia_both_masses 2 "inertia_both_masses.toml:8: \\[fibre\\] mass_per_length: give either density or mass_per_length"
         run ${data}/inertia_both_masses.toml)
cli_test(inertia_velocity_massless 2 "\\[initial\\] velocity: is for a fibre with mass"
         run ${data}/inertia_velocity_massless.toml)
cli_test(inertia_negative_density 2 "\\[fibre\\] density: must be 0 \\(no mass\\) or lie in \\[1, 1e5\\] kg/m\\^3"
         run ${data}/inertia_negative_density.toml)
cli_test(inertia_bad_velocity 2 "\\[initial\\] velocity: unknown value 'sideways'"
         run ${data}/inertia_bad_velocity.toml)
add_test(NAME cli.inertia_populations_runs_and_hfcrit
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/inertia.sh $<TARGET_FILE:fibreflow>
                 ${data} ${work}/inertia)

# Refuses an existing, non-empty output folder; --force overwrites it.
add_test(NAME cli.refuses_existing_output
         COMMAND ${expect} 4 "taken: output folder exists and is not empty" ${work}/refuses
                 --setup "mkdir taken && touch taken/precious" --
                 $<TARGET_FILE:fibreflow> run ${examples}/shear_rigid_straight.toml -o taken)
add_test(NAME cli.force_overwrites_output
         COMMAND ${expect} 0 "completed" ${work}/force
                 --setup "mkdir taken && touch taken/precious" --
                 $<TARGET_FILE:fibreflow> run ${examples}/shear_rigid_straight.toml -o taken --force)

# The continued rule from the command line: from these heights the kraft
# fibre slides over the slot and passes (cheap trials; from lower ones it
# passes too, after standing in the slot: docs/slot.md#continued-contact).
cli_test(hfcrit_continued_rule 2 "enters the slot from none of the 2 heights"
         hfcrit ${data}/slot_coarse.toml --rule continued --scan 2 --low 0.45e-3 --high 0.6e-3)
cli_test(hfcrit_unknown_rule 1 "rule"
         hfcrit ${data}/slot_coarse.toml --rule sticky)
cli_test(hfcrit_unwritable_output 4 "cannot create output folder"
         hfcrit ${data}/slot_coarse.toml -o /proc/fibreflow-cannot-write-here)
cli_test(output_is_a_file 4 "exists and is not a folder"
         run ${examples}/shear_rigid_straight.toml -o ${CMAKE_CURRENT_SOURCE_DIR}/data/long_run.toml)
# A symbolic link to nothing as -o (a probe saw "File exists").
add_test(NAME cli.output_is_a_dangling_link
         COMMAND sh -c "rm -f dangling && ln -s no-such-folder dangling && { \"$0\" run \"$1\" -o dangling -q 2> dangling.err; s=$?; grep -q 'dangling: a symbolic link to no-such-folder, which does not exist' dangling.err && test $s -eq 4; }"
                 $<TARGET_FILE:fibreflow> ${examples}/shear_rigid_straight.toml
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

# Identical runs write identical bytes; a run killed with SIGKILL leaves
# whole rows and a summary that says it did not finish.
add_test(NAME cli.deterministic_and_kill_safe
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/robustness.sh $<TARGET_FILE:fibreflow>
                 ${examples} ${data} ${work}/robustness)

# The convergence tables of docs/convergence.md, regenerated and checked.
if(FIBREFLOW_SLOW_CHECKS)
  add_test(NAME convergence_tables
           COMMAND $<TARGET_FILE:convergence_tables> ${CMAKE_CURRENT_BINARY_DIR}/convergence.md)
endif()

# ---- reliability: hostile input, concurrent runs, interrupts, full disks ----
cli_test(flow_solver_no_convergence 3 "Newton did not converge .*set \\[flow\\] reynolds_steps"
         run ${data}/slot_high_reynolds.toml -q)
cli_test(tiny_fine_spacing 2 "slot_tiny_spacing.toml:[0-9]+: \\[flow\\] slot channel: fine_spacing .* grid cells"
         run ${data}/slot_tiny_spacing.toml -q)
cli_test(subnormal_length 2 "subnormal_length.toml:3: \\[fibre\\] length: must be a normal positive number"
         run ${data}/subnormal_length.toml -q)
cli_test(hfcrit_tolerance_below_resolution 2 "below the floating-point resolution of heights"
         hfcrit ${data}/slot_coarse.toml --tolerance 1e-21)
cli_test(hfcrit_scan_too_large 2 "the scan needs 2 to 100000 heights"
         hfcrit ${data}/slot_coarse.toml --scan 1000000)
add_test(NAME cli.concurrent_runs_and_caches
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/concurrency.sh $<TARGET_FILE:fibreflow>
                 ${examples} ${data} ${work}/concurrency)
add_test(NAME cli.interrupts_and_full_disks
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/interrupts.sh $<TARGET_FILE:fibreflow>
                 ${data} ${work}/interrupts)
add_test(NAME cli.population_threads_ranks_resume_and_sweeps
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/population.sh $<TARGET_FILE:fibreflow>
                 ${data} ${work}/population)
cli_test(population_without_table 2 "no \\[population\\] table"
         population ${examples}/shear_rigid_straight.toml)
cli_test(population_bad_distribution 2 "population_bad.toml:[0-9]+: \\[population.length\\] distribution: unknown value 'gamma'"
         population ${data}/population_bad.toml)
# The default low end of hfcrit is the lowest height at which the fibre
# fits: for a curled fibre, ends down, it lies a sagitta above the wall.
cli_test(hfcrit_arc_default_bracket 0 "scan of 8 heights in \\[1\\.53e-05, 0\\.001\\] m.*height of the lowest"
         hfcrit ${data}/slot_coarse_arc.toml --reference lowest --scan 8 --tolerance 1e-5)

# ---- examples: every case in examples/ against stored results ---------------
# example_test(CASE COMMAND [--set TABLE KEY VALUE]... [-- ARG...]) runs
# `fibreflow COMMAND CASE` (CASE relative to examples/) in a copy of examples/
# and compares compact results (rows of time_series.csv, the contact, H_fcrit,
# a population's fibres) with tests/data/examples/<CASE without .toml>.<COMMAND>.json:
# tests/examples/run_example.py, tolerances and their reasons in
# tests/examples/compare_results.py. The test is examples.<CASE without .toml,
# / as .>.<COMMAND>, label "examples". To add an example, add its line here and
# write its reference with tools/update_example_references.sh, which also
# rewrites them all after a deliberate change of the results.
function(example_test case_file command)
  string(REGEX REPLACE "\\.toml$" "" stem ${case_file})
  string(REPLACE "/" "." name "examples.${stem}.${command}")
  add_test(NAME ${name}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/examples/run_example.py
                   --fibreflow $<TARGET_FILE:fibreflow> --examples ${examples}
                   --references ${data}/examples --work ${work}/${name}
                   ${case_file} ${command} ${ARGN})
  set_tests_properties(${name} PROPERTIES LABELS examples)
endfunction()

example_test(shear_rigid_straight.toml run)
example_test(thesis/fig713_r11m_a0.0078125deg_m3.toml run)
example_test(thesis/fig713_r22m_a0.00390625deg_m3.toml run)
example_test(thesis/fig713_r22m_a0.005208deg_m3.toml run)
example_test(thesis/fig713_r22m_a0.0078125deg_m3.toml run)
example_test(thesis/fig713_r22m_a0.03125deg_m3.toml run)
example_test(thesis/fig713_r343.8mm_a0.5deg_m0.toml run)
example_test(thesis/fig713_r343.8mm_a0.5deg_m1.toml run)
example_test(thesis/fig713_r343.8mm_a0.5deg_m2.toml run)
example_test(thesis/fig713_r343.8mm_a0.5deg_m3.toml run)
example_test(thesis/fig713_r343.8mm_a0.5deg_m4.toml run)
example_test(thesis/fig713_r44m_a0.0078125deg_m3.toml run)
example_test(thesis/fig713_r85.9mm_a2deg_m3.toml run)
example_test(thesis/fig713_straight_L3mm_m3.toml run)
# The slot cases: the trajectory from the case's own start, and H_fcrit.
example_test(slot/kraft_straight.toml run)
example_test(slot/kraft_straight.toml hfcrit)
example_test(slot/kraft_arc30.toml run)
example_test(slot/kraft_arc30.toml hfcrit)
example_test(slot/nylon_straight.toml run)
example_test(slot/nylon_straight.toml hfcrit)
example_test(slot/nylon_arc30.toml run)
example_test(slot/nylon_arc30.toml hfcrit)
# The rod model: the kinked kraft fibre in shear and over the slot.
example_test(rod/kinked_shear.toml run)
example_test(rod/kinked_slot.toml run)
example_test(rod/kinked_slot.toml hfcrit)
# Fibre inertia: the heavy kraft fibre over the slot (a run to its contact).
example_test(inertia/kraft_straight_heavy.toml run)

example_test(pulse/kraft_straight_foil.toml run)
# The pulp's 2000 fibres take 20 s: checked as committed, run with its first 24
# (fibre i depends on the seed and i only, so these are the full run's first 24).
example_test(population/kraft_pulp.toml population --set population count 24)
# The sweep's 16 points take 10 s (the flexible 1 mm fibre alone 4 s): checked
# as committed, run on 4 of them, one without a bracket ("enters from none").
example_test(sweep/straight_hfcrit_length_stiffness.toml sweep
             --set sweep.values fibre.length "[2.0e-3, 4.0e-3]"
             --set sweep.values fibre.bending_stiffness "[1.0e-12, 1.0e-9]")
# The tracer limit of slot passage against the concentration-profile model
# (docs/passage.md).
add_test(NAME passage.tracer_limit
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/passage/tracer_limit.py
                 $<TARGET_FILE:fibreflow> ${work}/passage.tracer_limit)

# tools/openfoam_slot.py says what is wrong rather than ending in a traceback:
# a Reynolds number OpenFOAM cannot take, and OpenFOAM not installed (PATH
# without it).
add_test(NAME tools.openfoam_slot_messages
         COMMAND bash -c "set -u
           out=$(/usr/bin/python3 \"$0\" --reynolds 0 2>&1); [ $? -eq 2 ] || exit 1
           echo \"$out\" | grep -q 'reynolds must be positive' || exit 1
           out=$(PATH=/nonexistent /usr/bin/python3 \"$0\" --fibreflow \"$1\" --work \"$2\" 2>&1)
           [ $? -eq 1 ] || exit 1
           echo \"$out\" | grep -q 'blockMesh not found: install OpenFOAM' || { echo \"$out\"; exit 1; }
           ! echo \"$out\" | grep -q Traceback"
           ${PROJECT_SOURCE_DIR}/tools/openfoam_slot.py $<TARGET_FILE:fibreflow>
           ${work}/tools.openfoam_slot_messages)

# The comparison itself: a reference passes against itself and values moved by
# half their tolerance, and fails when one moves by twice its tolerance.
add_test(NAME examples.compare_results
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/examples/test_compare_results.py
                 ${data}/examples/slot/kraft_straight.run.json)
set_tests_properties(examples.compare_results PROPERTIES LABELS examples)

# cmake --install and a project built against the installed package alone
# (docs/library.md). The build must be complete first: it installs what was
# built.
add_test(NAME install.consumer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/consumer.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} ${work}/install.consumer "${FIBREFLOW_SANITIZERS}")

# The layers are enforced by the build: an include of a higher layer's
# header does not compile in a lower layer (src/CMakeLists.txt).
add_test(NAME architecture.upward_include_fails
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/architecture/upward_include.sh ${CMAKE_CXX_COMPILER}
                 ${PROJECT_BINARY_DIR}/layers ${work}/architecture.upward_include_fails)
