// Case files: TOML in, validated parameters out (docs/case-file.md lists
// every key with its unit and default).
//
// Every problem is reported as an InputError naming the file, line, table
// and key: a missing or unknown key, a wrong type, a non-physical value.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

#include "fibreflow/base/names.hpp"
#include "fibreflow/contact/contact.hpp"
#include "fibreflow/fibre/fibre_model.hpp"
#include "fibreflow/fibre/modal_arc_model.hpp"
#include "fibreflow/flow/flow.hpp"
#include "fibreflow/flow/flow_spec.hpp"
#include "fibreflow/flow/slot_flow.hpp"
#include "fibreflow/flow/slot_pulse.hpp"
#include "fibreflow/geometry/rest_shape.hpp"
#include "fibreflow/geometry/walls.hpp"
#include "fibreflow/integrate/integrator.hpp"

namespace fibreflow {

/// The modal arc model's own settings ([fibre] model = "modal").
struct ModalFibreSpec {
  int modes = 3;              // m
  QuadratureSpec quadrature;  // the drag integrals' Gauss-Legendre panels
};

/// The rod model's own settings ([fibre] model = "rod").
struct RodFibreSpec {
  int segments = 32;                      // N
  RestShapeSpec rest_shape;               // arcs, kinks or a traced polyline
  std::filesystem::path rest_shape_file;  // where the polyline came from
};

/// One alternative per FibreModelKind, in its order.
using FibreModelSpec = std::variant<ModalFibreSpec, RodFibreSpec>;

struct FibreSpec {
  /// The model and its own settings.
  FibreModelSpec model_spec;
  double length = 0.0;             // m
  double diameter = 0.0;           // m
  double bending_stiffness = 0.0;  // N m^2
  double curvature = 0.0;          // 1/m (0: straight)
  // Inertia (docs/inertia.md): both 0 is the inertialess limit.
  double density = 0.0;          // rho_fibre (kg/m^3), if given
  double mass_per_length = 0.0;  // lambda (kg/m): given, or rho_fibre pi d^2 / 4
  bool mass_given = false;       // density or mass_per_length was set (0 included)

  FibreModelKind model() const { return static_cast<FibreModelKind>(model_spec.index()); }
  const ModalFibreSpec* modal() const { return std::get_if<ModalFibreSpec>(&model_spec); }
  ModalFibreSpec* modal() { return std::get_if<ModalFibreSpec>(&model_spec); }
  const RodFibreSpec* rod() const { return std::get_if<RodFibreSpec>(&model_spec); }
  RodFibreSpec* rod() { return std::get_if<RodFibreSpec>(&model_spec); }
  /// The modal model's mode count (0 for the rod).
  int modes() const { return modal() ? modal()->modes : 0; }
  /// A rod whose rest shape is not one circular arc (arcs, kinks, traced).
  bool shaped_rod() const {
    const RodFibreSpec* r = rod();
    return r && (!r->rest_shape.arcs.empty() || !r->rest_shape.kinks.empty() ||
                 !r->rest_shape.polyline.empty());
  }
};

struct FluidSpec {
  double viscosity = 1.0e-3;            // Pa s
  std::string resistance = "cox";       // cox | local-sbt | given
  ResistanceCoefficients coefficients;  // resolved k_n, k_t (N s/m^2)
  double density = 1000.0;              // rho_fluid (kg/m^3): with fibre inertia only
  double added_mass_coefficient = 1.0;  // C_a of normal motion (1: a circular cylinder)
};

/// A fibre with inertia's velocity at the start ([initial] velocity).
enum class StartVelocity { inertialess, rest, given };
inline constexpr std::array<EnumName<StartVelocity>, 3> start_velocity_names{
    {{StartVelocity::inertialess, "inertialess"},
     {StartVelocity::rest, "rest"},
     {StartVelocity::given, "given"}}};
inline std::string to_string(StartVelocity velocity) {
  return name_of(start_velocity_names, velocity);
}

struct InitialSpec {
  Eigen::Vector3d placement = Eigen::Vector3d::Zero();  // X (m), Y (m), phi (rad)
  std::vector<double> modal_amplitudes;                 // eta_i (m), size m
  /// With inertia, the start: settled in the flow at the inertialess
  /// velocity (FibreOdeSystem::settled_state), at rest, or a given rigid
  /// motion.
  StartVelocity velocity = StartVelocity::inertialess;
  Vec2 centroid_velocity = Vec2::Zero();  // given (m/s)
  double angular_velocity = 0.0;          // given (rad/s)
};

struct OutputSpec {
  std::vector<double> times;        // time-series rows (s), sorted, within the run
  std::vector<double> shape_times;  // fibre shapes (s), sorted, within the run
  int shape_points = 65;            // points along each written shape
  bool every_step = false;          // also write a row after every accepted step
};

/// How a run over the slot ends (docs/slot.md#contact).
struct ContactSpec {
  ContactRule rule = ContactRule::first_contact;
  /// The screen's positional decision, under either rule (docs/passage.md):
  /// the whole fibre this far below the slot entrance enters (m; 0: the
  /// slot's width); its rearmost point this far beyond the slot passes (m;
  /// 0: the fibre's length); held across the downstream edge this long, it
  /// is stapled (s, the continued rule; 0: 20 fibre lengths' travel).
  double entry_depth = 0.0;
  double pass_distance = 0.0;
  double staple_time = 0.0;
  double approach_rate = 2.0e4;  // continued: k in g . qdot >= -k gap (1/s)
  double impact_time = 0.0;      // continued, with inertia (s); 0: tau_n / 100
  /// The point whose height above the slotted wall is the starting height
  /// H_f (hfcrit, run --start-height, populations, sweeps).
  HeightReference height_reference = HeightReference::midpoint;
};

/// Walls given in the case ([walls]): for imported or analytic flows; the
/// slot-channel flow makes its own.
struct WallsSpec {
  std::vector<WallSegment> segments;
  std::vector<int> lines;  // each segment's line in the case file
  double outlet_x = std::numeric_limits<double>::infinity();  // m
};

struct CaseDescription {
  std::filesystem::path source;
  std::string name;
  FibreSpec fibre;
  FluidSpec fluid;
  FlowSpec flow;
  InitialSpec initial;
  IntegratorSettings integrator;
  double start_time = 0.0;  // s
  double end_time = 0.0;    // s
  OutputSpec output;
  ContactSpec contact;
  WallsSpec walls;
  /// The case as read, defaults filled in, in SI units (for the summary).
  nlohmann::ordered_json echo;
  /// The case file's text, for the tables read by other modules
  /// ([population]: population.hpp, [sweep]: sweep.hpp), which vary the
  /// case and read it again.
  std::string text;
  bool has_population = false;
  bool has_sweep = false;
};

/// Reads and validates a case file. Throws InputError.
CaseDescription read_case_file(const std::filesystem::path& path);
/// Same from TOML text; `source_name` names it in messages.
CaseDescription read_case_text(const std::string& text, const std::string& source_name);

/// Puts another fibre into a validated case, as if [fibre] had described
/// it: `fibre`'s model settings, length, diameter, stiffness and rest shape
/// (its curvature, or the rod's arcs, kinks or polyline for its length),
/// with what follows from the fibre derived again as the reader derives it
/// (the cox or local-SBT resistance coefficients, the mass per length of a
/// given density, the rod's segment angles) and checked as the reader
/// checks it. The flow, walls, placement and every other table stay. Throws
/// InputError naming the quantity ("[fibre] length = ...: ...").
void set_fibre(CaseDescription& description, FibreSpec fibre);

/// The same rest shape for a fibre of `length`: a rod's arcs, kinks and
/// traced polyline scaled by length / fibre.length (curvatures divided by
/// it, turn angles kept), a circular arc's curvature divided by it (its arc
/// angle kept).
FibreSpec scaled_fibre(const FibreSpec& fibre, double length);

/// A traced rest shape's polyline: "x,y" per line in any unit (a header line
/// and lines starting with '#' are skipped). Throws InputError naming the
/// file and line.
std::vector<Vec2> read_rest_polyline(const std::filesystem::path& path);

/// The case's walls: the slot-channel outline, or [walls] checked against
/// the flow (a gridded field's walls must close its fluid region). Throws
/// InputError naming the wall.
Walls make_walls(const CaseDescription& description, const FlowField& flow);

/// Where a pulsating slot flow keeps its closed-slot field, beside the
/// steady field's cache: slot_flow.flow.vtk -> slot_flow.closed-slot.flow.vtk
/// (other names: field.vtk -> field.closed-slot.vtk).
std::filesystem::path closed_slot_cache(const std::filesystem::path& cache);

/// The model, flow and initial state a validated case describes.
std::shared_ptr<FibreModel> make_fibre_model(const CaseDescription& description);
/// The model a fibre's spec describes (its own settings: a ModalFibreSpec
/// or a RodFibreSpec), with the local drag law's coefficients.
std::shared_ptr<FibreModel> make_fibre_model(const FibreSpec& fibre,
                                             const ResistanceCoefficients& coefficients);
FlowPtr make_flow(const FlowSpec& spec);
Eigen::VectorXd initial_state(const CaseDescription& description);
/// The same for a model already made from the description.
Eigen::VectorXd initial_state(const CaseDescription& description, const FibreModel& model);

}  // namespace fibreflow
