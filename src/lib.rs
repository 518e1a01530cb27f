//! Shoal: spectral photon-map simulation of light in coastal waters.
pub mod lang;
pub mod scene;
