//! Populations of occupants from anthropometric survey data: the ANSUR II statistics (`ansur`,
//! `percentile`), NHANES adults (`nhanes`), seeded multivariate-normal sampling (`mvn`) with random,
//! Latin-hypercube, Sobol and stratified designs, and population files (`file`).

pub mod ansur;
pub mod file;
pub mod mvn;
pub mod nhanes;
pub mod percentile;

pub use ansur::{AnsurSubject, BodyStatistics, percentile, read_ansur};
pub use file::load_population;
pub use mvn::MultivariateNormal;
pub use percentile::{AnsurDerived, named_subject, normal_quantile, percentile_subject};
