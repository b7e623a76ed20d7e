//! The typed FMI 2.0 model description (`fmiModelDescription` and everything below it).
//!
//! Attribute names follow the XML schema in snake_case. Attributes that have a schema default are
//! plain fields holding that default when absent (the writer omits them when they equal it);
//! attributes without a default are `Option`s.

use serde::{Deserialize, Serialize};

/// Root element `fmiModelDescription`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelDescription {
    /// `fmiVersion`, must be "2.0".
    pub fmi_version: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid`, must match the one the binary checks at instantiation.
    pub guid: String,
    /// `description`.
    pub description: Option<String>,
    /// `author`.
    pub author: Option<String>,
    /// `version` (of the model, not of FMI).
    pub version: Option<String>,
    /// `copyright`.
    pub copyright: Option<String>,
    /// `license`.
    pub license: Option<String>,
    /// `generationTool`.
    pub generation_tool: Option<String>,
    /// `generationDateAndTime` (xs:dateTime, kept as text).
    pub generation_date_and_time: Option<String>,
    /// `variableNamingConvention` (default flat).
    pub variable_naming_convention: VariableNamingConvention,
    /// `numberOfEventIndicators`.
    pub number_of_event_indicators: Option<u32>,
    /// `ModelExchange` element, if the FMU supports model exchange.
    pub model_exchange: Option<ModelExchange>,
    /// `CoSimulation` element, if the FMU supports co-simulation.
    pub co_simulation: Option<CoSimulation>,
    /// `UnitDefinitions/Unit` (empty: element absent).
    pub unit_definitions: Vec<Unit>,
    /// `TypeDefinitions/SimpleType` (empty: element absent).
    pub type_definitions: Vec<SimpleType>,
    /// `LogCategories/Category` (empty: element absent).
    pub log_categories: Vec<Category>,
    /// `DefaultExperiment`.
    pub default_experiment: Option<DefaultExperiment>,
    /// `VendorAnnotations/Tool` (empty: element absent).
    pub vendor_annotations: Vec<Tool>,
    /// `ModelVariables/ScalarVariable`, in file order (index i+1 in ModelStructure is element i).
    pub model_variables: Vec<ScalarVariable>,
    /// `ModelStructure`.
    pub model_structure: ModelStructure,
}

/// `variableNamingConvention`: how variable names are to be interpreted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum VariableNamingConvention {
    /// Names are arbitrary strings (the default).
    #[default]
    Flat,
    /// Names follow the structured grammar, e.g. `porosity[3]` or `a.b[2,1]`.
    Structured,
}

/// `ModelExchange` capabilities (read and kept; hotbed units are co-simulation only).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelExchange {
    /// `modelIdentifier`: the binary's file name stem and function prefix.
    pub model_identifier: String,
    /// `needsExecutionTool`.
    pub needs_execution_tool: bool,
    /// `completedIntegratorStepNotNeeded`.
    pub completed_integrator_step_not_needed: bool,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub can_be_instantiated_only_once_per_process: bool,
    /// `canNotUseMemoryManagementFunctions`.
    pub can_not_use_memory_management_functions: bool,
    /// `canGetAndSetFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
    /// `providesDirectionalDerivative`.
    pub provides_directional_derivative: bool,
    /// `SourceFiles/File name` (empty: element absent).
    pub source_files: Vec<String>,
}

/// `CoSimulation` capabilities.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CoSimulation {
    /// `modelIdentifier`: the binary's file name stem (`binaries/<platform>/<id>.so`).
    pub model_identifier: String,
    /// `needsExecutionTool`.
    pub needs_execution_tool: bool,
    /// `canHandleVariableCommunicationStepSize`.
    pub can_handle_variable_communication_step_size: bool,
    /// `canInterpolateInputs`.
    pub can_interpolate_inputs: bool,
    /// `maxOutputDerivativeOrder` (default 0).
    pub max_output_derivative_order: u32,
    /// `canRunAsynchronuously` (sic, the schema's spelling).
    pub can_run_asynchronuously: bool,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub can_be_instantiated_only_once_per_process: bool,
    /// `canNotUseMemoryManagementFunctions`.
    pub can_not_use_memory_management_functions: bool,
    /// `canGetAndSetFMUstate`.
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate`.
    pub can_serialize_fmu_state: bool,
    /// `providesDirectionalDerivative`.
    pub provides_directional_derivative: bool,
    /// `SourceFiles/File name` (empty: element absent).
    pub source_files: Vec<String>,
}

/// `UnitDefinitions/Unit`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Unit {
    /// `name`, e.g. "m/s", referenced by `unit` attributes.
    pub name: String,
    /// `BaseUnit`: the SI decomposition.
    pub base_unit: Option<BaseUnit>,
    /// `DisplayUnit` children.
    pub display_units: Vec<DisplayUnit>,
}

/// `BaseUnit`: value_SI = factor * value_unit + offset, unit = kg^kg m^m s^s A^A K^K mol^mol cd^cd rad^rad.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BaseUnit {
    /// Exponent of kilogram.
    pub kg: i32,
    /// Exponent of metre.
    pub m: i32,
    /// Exponent of second.
    pub s: i32,
    /// Exponent of ampere (attribute `A`).
    pub a: i32,
    /// Exponent of kelvin (attribute `K`).
    pub k: i32,
    /// Exponent of mole.
    pub mol: i32,
    /// Exponent of candela.
    pub cd: i32,
    /// Exponent of radian.
    pub rad: i32,
    /// `factor` (default 1).
    pub factor: f64,
    /// `offset` (default 0).
    pub offset: f64,
}

impl Default for BaseUnit {
    fn default() -> Self {
        BaseUnit {
            kg: 0,
            m: 0,
            s: 0,
            a: 0,
            k: 0,
            mol: 0,
            cd: 0,
            rad: 0,
            factor: 1.0,
            offset: 0.0,
        }
    }
}

/// `DisplayUnit`: value_display = factor * value_unit + offset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DisplayUnit {
    /// `name`, e.g. "mm".
    pub name: String,
    /// `factor` (default 1).
    pub factor: f64,
    /// `offset` (default 0).
    pub offset: f64,
}

/// `TypeDefinitions/SimpleType`: a named type that variables refer to by `declaredType`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimpleType {
    /// `name`.
    pub name: String,
    /// `description`.
    pub description: Option<String>,
    /// The single type child (`start`, `derivative`, `reinit`, `declaredType` unused here).
    pub kind: VariableKind,
}

/// `LogCategories/Category`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Category {
    /// `name`, passed to fmi2SetDebugLogging.
    pub name: String,
    /// `description`.
    pub description: Option<String>,
}

/// `DefaultExperiment` \[s\].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DefaultExperiment {
    /// `startTime` \[s\].
    pub start_time: Option<f64>,
    /// `stopTime` \[s\].
    pub stop_time: Option<f64>,
    /// `tolerance` \[-\] (relative).
    pub tolerance: Option<f64>,
    /// `stepSize` \[s\] (communication step).
    pub step_size: Option<f64>,
}

/// A `Tool` element of `VendorAnnotations` or of a variable's `Annotations`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Tool {
    /// `name` of the tool.
    pub name: String,
    /// The element's inner XML, verbatim (not interpreted).
    pub content: String,
}

/// `causality` of a ScalarVariable (default local).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Causality {
    /// Independent parameter, set before initialization.
    Parameter,
    /// Computed from parameters during initialization.
    CalculatedParameter,
    /// Set by the master.
    Input,
    /// Read by the master.
    Output,
    /// Internal (the default).
    #[default]
    Local,
    /// The independent variable (time).
    Independent,
}

/// `variability` of a ScalarVariable (default continuous).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Fixed after initialization.
    Fixed,
    /// Changes only at events (set by the master between steps).
    Tunable,
    /// Changes only at events.
    Discrete,
    /// Changes continuously (the default; only for Real).
    #[default]
    Continuous,
}

/// `initial` of a ScalarVariable (no single default: it depends on causality and variability).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Initial {
    /// The start value is used as is.
    Exact,
    /// The start value is a guess for an iteration.
    Approx,
    /// Computed during initialization (no start value).
    Calculated,
}

/// One element of `dependenciesKind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DependencyKind {
    /// Functional, possibly non-linear.
    Dependent,
    /// Linear with a constant factor.
    Constant,
    /// Linear with a factor that is fixed after initialization.
    Fixed,
    /// Linear with a factor that changes only at events (tunable).
    Tunable,
    /// Linear with a factor that changes only at events.
    Discrete,
}

/// The base type of a variable, without attributes (for per-type value-reference spaces).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BaseType {
    /// fmi2Real.
    Real,
    /// fmi2Integer (Enumeration variables are accessed as Integer too).
    Integer,
    /// fmi2Boolean.
    Boolean,
    /// fmi2String.
    String,
}

/// `ModelVariables/ScalarVariable`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScalarVariable {
    /// `name` (unique).
    pub name: String,
    /// `valueReference`, unique per base type.
    pub value_reference: u32,
    /// `description`.
    pub description: Option<String>,
    /// `causality` (default local).
    pub causality: Causality,
    /// `variability` (default continuous).
    pub variability: Variability,
    /// `initial`.
    pub initial: Option<Initial>,
    /// `canHandleMultipleSetPerTimeInstant` (only meaningful for inputs).
    pub can_handle_multiple_set_per_time_instant: Option<bool>,
    /// Exactly one type child with its attributes.
    pub kind: VariableKind,
    /// `Annotations/Tool` (empty: element absent).
    pub annotations: Vec<Tool>,
}

/// The type child of a ScalarVariable or SimpleType.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum VariableKind {
    /// `<Real .../>`.
    Real(RealAttributes),
    /// `<Integer .../>`.
    Integer(IntegerAttributes),
    /// `<Boolean .../>`.
    Boolean(BooleanAttributes),
    /// `<String .../>`.
    String(StringAttributes),
    /// `<Enumeration .../>` (Items only in a SimpleType).
    Enumeration(EnumerationAttributes),
}

/// Attributes of `<Real>`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RealAttributes {
    /// `declaredType`: name of a SimpleType.
    pub declared_type: Option<String>,
    /// `quantity`, e.g. "Temperature".
    pub quantity: Option<String>,
    /// `unit`: name of a Unit.
    pub unit: Option<String>,
    /// `displayUnit`: name of a DisplayUnit of `unit`.
    pub display_unit: Option<String>,
    /// `relativeQuantity` (default false).
    pub relative_quantity: bool,
    /// `min`.
    pub min: Option<f64>,
    /// `max`.
    pub max: Option<f64>,
    /// `nominal`.
    pub nominal: Option<f64>,
    /// `unbounded` (default false).
    pub unbounded: bool,
    /// `start`.
    pub start: Option<f64>,
    /// `derivative`: 1-based index of the variable this one is the derivative of.
    pub derivative: Option<u32>,
    /// `reinit` (default false).
    pub reinit: bool,
}

/// Attributes of `<Integer>`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IntegerAttributes {
    /// `declaredType`.
    pub declared_type: Option<String>,
    /// `quantity`.
    pub quantity: Option<String>,
    /// `min`.
    pub min: Option<i32>,
    /// `max`.
    pub max: Option<i32>,
    /// `start`.
    pub start: Option<i32>,
}

/// Attributes of `<Boolean>`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BooleanAttributes {
    /// `declaredType`.
    pub declared_type: Option<String>,
    /// `start`.
    pub start: Option<bool>,
}

/// Attributes of `<String>`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StringAttributes {
    /// `declaredType`.
    pub declared_type: Option<String>,
    /// `start`.
    pub start: Option<String>,
}

/// Attributes of `<Enumeration>` (and its `Item`s when inside a SimpleType).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EnumerationAttributes {
    /// `declaredType` (required on a ScalarVariable, absent in a SimpleType).
    pub declared_type: Option<String>,
    /// `quantity`.
    pub quantity: Option<String>,
    /// `min`.
    pub min: Option<i32>,
    /// `max`.
    pub max: Option<i32>,
    /// `start`.
    pub start: Option<i32>,
    /// `Item` children (SimpleType only).
    pub items: Vec<EnumerationItem>,
}

/// `Item` of an enumeration SimpleType.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EnumerationItem {
    /// `name`.
    pub name: String,
    /// `value`.
    pub value: i32,
    /// `description`.
    pub description: Option<String>,
}

/// `ModelStructure`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelStructure {
    /// `Outputs/Unknown`: every variable with causality output, in order.
    pub outputs: Vec<Unknown>,
    /// `Derivatives/Unknown`: state derivatives (model exchange).
    pub derivatives: Vec<Unknown>,
    /// `InitialUnknowns/Unknown`.
    pub initial_unknowns: Vec<Unknown>,
}

/// `Unknown`: a variable (1-based `index` into ModelVariables) and what it depends on.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Unknown {
    /// `index`: 1-based position in ModelVariables.
    pub index: u32,
    /// `dependencies`: `None` = attribute absent (depends on everything),
    /// `Some(vec![])` = `dependencies=""` (depends on nothing), else 1-based indices.
    pub dependencies: Option<Vec<u32>>,
    /// `dependenciesKind`, same length as `dependencies` when present.
    pub dependencies_kind: Option<Vec<DependencyKind>>,
}
