//! Populations of occupants from anthropometric survey data. So far: the ANSUR II statistics
//! (`ansur`) and seeded multivariate-normal sampling of body dimensions (`mvn`); population files,
//! sampling designs and the scaling rules of the populations issue build on these.

pub mod ansur;
pub mod file;
pub mod mvn;
pub mod nhanes;
pub mod percentile;

pub use ansur::{AnsurSubject, BodyStatistics, percentile, read_ansur};
pub use file::load_population;
pub use mvn::MultivariateNormal;
pub use percentile::{AnsurDerived, normal_quantile, percentile_subject};
