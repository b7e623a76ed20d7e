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
mod types;

pub use error::Error;
pub use types::*;

impl ModelDescription {
    /// Parse and validate a model description.
    pub fn from_xml(xml: &str) -> Result<ModelDescription, Error> {
        Err(Error::at(xml, 0, "", "reader not implemented yet"))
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

    /// The XML text, with the `<?xml ...?>` declaration.
    pub fn to_xml(&self) -> String {
        String::new()
    }
}
