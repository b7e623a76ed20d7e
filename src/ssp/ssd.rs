//! The parts of an SSP 1.0 `SystemStructure.ssd` hotbed writes and reads ([`Ssd`]: components
//! with their connectors and parameter values, connections, the default experiment and
//! hotbed's annotation), and the namespaces and names of the standard.

use modeldescription::BaseType;

pub const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
pub const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
/// Namespace of hotbed's own annotation element.
pub const NS_HOTBED: &str = "urn:hotbed:ssp:cosim";
/// `type` of hotbed's `ssc:Annotation` (macro step and scheme) in `ssd:DefaultExperiment`.
pub const ANNOTATION_TYPE: &str = "org.hotbed.cosim";
/// The default SSD of a package.
pub const SSD_FILE: &str = "SystemStructure.ssd";
/// MIME type of an FMU component.
pub const FMU_MIME: &str = "application/x-fmu-sharedlibrary";

/// A parameter value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
    /// An Enumeration item by name.
    Enumeration(String),
}

/// `kind` of an `ssd:Connector`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Input,
    Output,
    Parameter,
    CalculatedParameter,
    Inout,
}

impl Kind {
    pub(super) fn as_str(self) -> &'static str {
        match self {
            Kind::Input => "input",
            Kind::Output => "output",
            Kind::Parameter => "parameter",
            Kind::CalculatedParameter => "calculatedParameter",
            Kind::Inout => "inout",
        }
    }
    pub(super) fn parse(s: &str) -> Option<Kind> {
        Some(match s {
            "input" => Kind::Input,
            "output" => Kind::Output,
            "parameter" => Kind::Parameter,
            "calculatedParameter" => Kind::CalculatedParameter,
            "inout" => Kind::Inout,
            _ => return None,
        })
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Connector {
    pub name: String,
    pub kind: Kind,
    /// The `ssc:` type element (`Enumeration` is written as Integer's base type here).
    pub ty: Option<BaseType>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    pub name: String,
    /// URI of the FMU relative to the SSD, e.g. `resources/hotbed_gas.fmu`.
    pub source: String,
    pub connectors: Vec<Connector>,
    /// Parameter values bound to the component (names relative to it).
    pub parameters: Vec<(String, Value)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub start_element: String,
    pub start_connector: String,
    pub end_element: String,
    pub end_connector: String,
}

/// The parts of a `SystemStructure.ssd` hotbed writes and reads.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ssd {
    /// `name` of the SSD and of its system.
    pub name: String,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    /// Macro step \[s\] (hotbed's annotation).
    pub step: Option<f64>,
    /// Coupling scheme (hotbed's annotation), as `hotbed cosim` names it.
    pub scheme: Option<String>,
}
