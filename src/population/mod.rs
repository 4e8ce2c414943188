//! Populations of occupants from anthropometric survey data: the ANSUR II statistics (`ansur`,
//! `percentile`), NHANES adults (`nhanes`), seeded multivariate-normal sampling (`mvn`) with random,
//! Latin-hypercube, Sobol (`sobol`) and stratified designs, and population files (`file`).

pub mod ansur;
pub mod file;
pub mod mvn;
pub mod nhanes;
pub mod percentile;
pub mod sobol;

pub use ansur::{AnsurSubject, BodyStatistics, percentile, read_ansur};
pub use file::load_population;
pub use mvn::MultivariateNormal;
pub use percentile::{AnsurDerived, normal_quantile, percentile_subject};
