//! Transcriptions: one [`crate::problem::Problem`], several methods, each
//! producing an [`crate::nlp::NlpProblem`] (Sec. 3.4, Table 3.1).

pub mod vmc;
pub mod vmc_lemmas;
