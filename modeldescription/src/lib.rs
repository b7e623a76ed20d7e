//! Typed FMI 2.0 model descriptions (`modelDescription.xml`): read with positions in every error,
//! validate, and write back in O(n).
//!
//! ```
//! use modeldescription::ModelDescription;
//! let xml = r#"<?xml version="1.0" encoding="UTF-8"?>
//! <fmiModelDescription fmiVersion="2.0" modelName="m" guid="{1}">
//!   <ModelVariables>
//!     <ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable>
//!   </ModelVariables>
//!   <ModelStructure><Outputs><Unknown index="1" dependencies=""/></Outputs></ModelStructure>
//! </fmiModelDescription>"#;
//! let md = ModelDescription::from_xml(xml).unwrap();
//! assert_eq!(md.model_structure.outputs[0].dependencies, Some(vec![]));
//! assert_eq!(ModelDescription::from_xml(&md.to_xml()).unwrap(), md);
//! ```

mod error;
mod read;
mod types;
mod write;

pub use error::Error;
pub use types::*;

impl ModelDescription {
    /// Parse and validate a model description.
    pub fn from_xml(xml: &str) -> Result<ModelDescription, Error> {
        read::parse(xml)
    }

    /// Read and parse `path`.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<ModelDescription, Error> {
        let path = path.as_ref();
        let xml = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        })?;
        ModelDescription::from_xml(&xml)
    }
}

impl ModelDescription {
    /// An empty FMI 2.0 description (no variables) with the required attributes.
    pub fn new(model_name: &str, guid: &str) -> ModelDescription {
        ModelDescription {
            fmi_version: "2.0".into(),
            model_name: model_name.into(),
            guid: guid.into(),
            ..ModelDescription::default()
        }
    }

    /// Check what `from_xml` checks (fmiVersion, unique value references, indices in range...)
    /// on a description built in code; positions refer to the text `to_xml` writes.
    pub fn validate(&self) -> Result<(), Error> {
        ModelDescription::from_xml(&self.to_xml()).map(|_| ())
    }

    /// The first variable called `name` (linear scan; for many look-ups use [`Self::name_index`]).
    pub fn variable_by_name(&self, name: &str) -> Option<&ScalarVariable> {
        self.model_variables.iter().find(|v| v.name == name)
    }

    /// Map from variable name to its 0-based position in `model_variables`.
    pub fn name_index(&self) -> std::collections::HashMap<&str, usize> {
        self.model_variables
            .iter()
            .enumerate()
            .map(|(i, v)| (v.name.as_str(), i))
            .collect()
    }

    /// The variable with value reference `vr` of base type `ty` (linear scan).
    pub fn variable_by_vr(&self, ty: BaseType, vr: u32) -> Option<&ScalarVariable> {
        self.model_variables
            .iter()
            .find(|v| v.value_reference == vr && v.base_type() == ty)
    }

    /// Value references of all variables of base type `ty`, in file order.
    pub fn vrs(&self, ty: BaseType) -> Vec<u32> {
        self.model_variables
            .iter()
            .filter(|v| v.base_type() == ty)
            .map(|v| v.value_reference)
            .collect()
    }

    /// Value references of all Real variables, in file order.
    pub fn real_vrs(&self) -> Vec<u32> {
        self.vrs(BaseType::Real)
    }

    /// Value references of all Integer and Enumeration variables, in file order.
    pub fn integer_vrs(&self) -> Vec<u32> {
        self.vrs(BaseType::Integer)
    }

    /// Value references of all Boolean variables, in file order.
    pub fn boolean_vrs(&self) -> Vec<u32> {
        self.vrs(BaseType::Boolean)
    }

    /// Value references of all String variables, in file order.
    pub fn string_vrs(&self) -> Vec<u32> {
        self.vrs(BaseType::String)
    }

    /// Variables with the given causality, in file order.
    pub fn variables_with(&self, causality: Causality) -> impl Iterator<Item = &ScalarVariable> {
        self.model_variables
            .iter()
            .filter(move |v| v.causality == causality)
    }

    /// Input variables, in file order.
    pub fn inputs(&self) -> impl Iterator<Item = &ScalarVariable> {
        self.variables_with(Causality::Input)
    }

    /// Output variables, in file order.
    pub fn outputs(&self) -> impl Iterator<Item = &ScalarVariable> {
        self.variables_with(Causality::Output)
    }

    /// Parameter variables, in file order.
    pub fn parameters(&self) -> impl Iterator<Item = &ScalarVariable> {
        self.variables_with(Causality::Parameter)
    }

    /// 1-based indices that `InitialUnknowns` must list (FMI 2.0 section 2.2.8, as fmpy checks):
    /// outputs whose effective initial is approx or calculated, and calculated parameters
    /// (states and derivatives of model exchange are not included).
    pub fn expected_initial_unknowns(&self) -> Vec<u32> {
        self.model_variables
            .iter()
            .enumerate()
            .filter(|(_, v)| match v.causality {
                Causality::Output => matches!(
                    v.effective_initial(),
                    Some(Initial::Approx | Initial::Calculated)
                ),
                Causality::CalculatedParameter => true,
                _ => false,
            })
            .map(|(i, _)| i as u32 + 1)
            .collect()
    }

    /// 1-based ModelStructure indices of the output variables (what `Outputs` must list).
    pub fn output_indices(&self) -> Vec<u32> {
        self.model_variables
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Output)
            .map(|(i, _)| i as u32 + 1)
            .collect()
    }
}

impl ScalarVariable {
    /// A variable of type `kind` with defaults elsewhere (local, continuous, no description).
    pub fn new(name: &str, value_reference: u32, kind: VariableKind) -> ScalarVariable {
        ScalarVariable {
            name: name.into(),
            value_reference,
            description: None,
            causality: Causality::default(),
            variability: Variability::default(),
            initial: None,
            can_handle_multiple_set_per_time_instant: None,
            kind,
            annotations: Vec::new(),
        }
    }

    /// The base type, i.e. which fmi2Get/Set family accesses it (Enumeration: Integer).
    pub fn base_type(&self) -> BaseType {
        self.kind.base_type()
    }

    /// `initial`, or its FMI 2.0 default for this causality and variability when absent
    /// (`None` where initial is not allowed: inputs and the independent variable).
    pub fn effective_initial(&self) -> Option<Initial> {
        if self.initial.is_some() {
            return self.initial;
        }
        match (self.causality, self.variability) {
            (Causality::Input | Causality::Independent, _) => None,
            (Causality::Parameter, _) => Some(Initial::Exact),
            (Causality::CalculatedParameter, _) => Some(Initial::Calculated),
            (Causality::Output | Causality::Local, Variability::Constant) => Some(Initial::Exact),
            (Causality::Output | Causality::Local, _) => Some(Initial::Calculated),
        }
    }

    /// The Real attributes, if this is a Real variable.
    pub fn real(&self) -> Option<&RealAttributes> {
        match &self.kind {
            VariableKind::Real(r) => Some(r),
            _ => None,
        }
    }
}

impl VariableKind {
    /// The base type (Enumeration: Integer).
    pub fn base_type(&self) -> BaseType {
        match self {
            VariableKind::Real(_) => BaseType::Real,
            VariableKind::Integer(_) | VariableKind::Enumeration(_) => BaseType::Integer,
            VariableKind::Boolean(_) => BaseType::Boolean,
            VariableKind::String(_) => BaseType::String,
        }
    }
}

impl Unknown {
    /// An Unknown with `dependencies` (`None`: depends on everything) and no dependenciesKind.
    pub fn new(index: u32, dependencies: Option<Vec<u32>>) -> Unknown {
        Unknown {
            index,
            dependencies,
            dependencies_kind: None,
        }
    }
}
