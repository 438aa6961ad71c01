//! Models shared by the root benches (`step`, `contact_against_elements`): the builders of
//! `flem bench` (`flem::bench_model`), so that both measure the same models. Each bench
//! uses a part of them.
#![allow(unused_imports)]

pub use flem::bench_model::{
    drive_in_shear, elastic, model_of, model_of_materials, mohr_coulomb, mohr_coulomb_model,
    sheared_model, step_until_yielding, yielding_in_shear,
};
