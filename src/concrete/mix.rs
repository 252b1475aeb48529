//! Mixes: Table 1 (proportions) and Table 2 (model parameters) of [Li2019], from
//! `data/mixes.toml`. A user adds a mix by adding a table.

use crate::rheology::vgm::VgmParams;
use crate::scene::schema::WallSlipSpec;
use crate::sph::Real;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The mixes file shipped with calib (embedded, so a run needs no file when it uses the
/// defaults).
pub const SHIPPED_MIXES: &str = include_str!("../../data/mixes.toml");
/// Its path in the repository (for messages and manifests).
pub const SHIPPED_MIXES_PATH: &str = "data/mixes.toml";

/// The boundary-restraint parameters of a mix (Eqs. 12-13).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RestraintParams {
    /// gamma_f, the cap of Eq. 12 (> 0).
    pub strain_limit: Real,
    /// a, Pa.
    pub a_pa: Real,
    /// b, Pa.
    pub b_pa: Real,
}

/// The Bingham baseline of a mix.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BinghamParams {
    pub yield_stress_pa: Real,
    pub plastic_viscosity_pa_s: Real,
}

/// One mix, `[NAME]` in the mixes file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Mix {
    /// Where the values come from.
    #[serde(default)]
    pub source: String,
    /// Mix proportions, kg per m^3 of concrete (Table 1).
    #[serde(default)]
    pub proportions_kg_m3: BTreeMap<String, Real>,
    /// Fresh density, kg/m^3 (default: the sum of the proportions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density_kg_m3: Option<Real>,
    /// Slump flow, m (optional; used for the Bingham baseline's default yield stress).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slump_flow_m: Option<Real>,
    pub vgm: VgmParams,
    pub restraint: RestraintParams,
    pub wall_slip: WallSlipSpec,
    /// The Bingham baseline (default: see [`Mix::bingham`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bingham: Option<BinghamParams>,
}

/// A mix with its name, after validation.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct NamedMix {
    pub name: String,
    #[serde(flatten)]
    pub mix: Mix,
}

#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct MixError {
    pub file: String,
    pub message: String,
}

impl Mix {
    /// The fresh density, kg/m^3.
    pub fn density(&self) -> Real {
        self.density_kg_m3
            .unwrap_or_else(|| self.proportions_kg_m3.values().sum())
    }

    /// The Bingham baseline: the `[NAME.bingham]` table, or by default eta_b = the VGM's eta
    /// and tau_0 from the slump flow by the spread formula of Roussel & Coussot (2005),
    /// tau_0 = 225 rho g V^2 / (128 pi^2 R^5), V = 5.5 L (Abrams cone), R = slump flow / 2;
    /// without a slump flow, tau_0 = C_w1. An assumption of calib: the paper gives no Bingham
    /// parameters.
    pub fn bingham(&self) -> BinghamParams {
        if let Some(b) = &self.bingham {
            return b.clone();
        }
        let tau0 = match self.slump_flow_m {
            Some(sf) => {
                let r = 0.5 * sf;
                let v: Real = 5.5e-3;
                let pi = std::f64::consts::PI as Real;
                225.0 * self.density() * 9.81 * v * v / (128.0 * pi * pi * r.powi(5))
            }
            None => self.vgm.water_suction_pa,
        };
        BinghamParams {
            yield_stress_pa: tau0,
            plastic_viscosity_pa_s: self.vgm.viscosity_pa_s,
        }
    }

    /// Range checks; messages name the mix and the key.
    pub fn validate(&self, name: &str) -> Result<(), String> {
        let key = |k: &str, m: String| format!("mix \"{name}\": {k}{m}");
        // crate::check's error, in the mix's words
        let bad = |b: crate::check::BadValue| format!("mix \"{name}\": {b}");
        for (k, v) in &self.proportions_kg_m3 {
            crate::check::non_negative(&format!("proportions_kg_m3.{k}"), *v).map_err(bad)?;
        }
        crate::check::positive("density_kg_m3", self.density()).map_err(|e| {
            bad(e.expecting(
                "a finite value > 0 (give density_kg_m3 or the proportions_kg_m3 table)",
            ))
        })?;
        if let Some(s) = self.slump_flow_m {
            crate::check::positive("slump_flow_m", s).map_err(bad)?;
        }
        if self.vgm.restraint.is_some() {
            return Err(key(
                "vgm.restraint",
                ": the restraint parameters go in the mix's own [NAME.restraint] table".into(),
            ));
        }
        self.vgm
            .validate()
            .map_err(|m| format!("mix \"{name}\": vgm.{m}"))?;
        let r = &self.restraint;
        crate::check::positive("restraint.strain_limit", r.strain_limit).map_err(bad)?;
        for (k, v) in [("restraint.a_pa", r.a_pa), ("restraint.b_pa", r.b_pa)] {
            crate::check::finite(k, v).map_err(bad)?;
        }
        let w = &self.wall_slip;
        for (k, v) in [
            ("wall_slip.yield_stress_pa", w.yield_stress_pa),
            ("wall_slip.viscosity_pa_s_per_m", w.viscosity_pa_s_per_m),
        ] {
            crate::check::non_negative(k, v).map_err(bad)?;
        }
        crate::check::positive("wall_slip.creep_speed_m_s", w.creep_speed_m_s).map_err(bad)?;
        if let Some(b) = &self.bingham {
            for (k, v) in [
                ("bingham.yield_stress_pa", b.yield_stress_pa),
                ("bingham.plastic_viscosity_pa_s", b.plastic_viscosity_pa_s),
            ] {
                crate::check::non_negative(k, v).map_err(bad)?;
            }
        }
        Ok(())
    }
}

/// All mixes of a file, by name (sorted).
#[derive(Clone, Debug)]
pub struct MixBook {
    pub file: String,
    pub mixes: BTreeMap<String, Mix>,
}

impl MixBook {
    /// The mixes shipped in `data/mixes.toml`.
    pub fn shipped() -> MixBook {
        MixBook::parse(SHIPPED_MIXES, SHIPPED_MIXES_PATH).expect("the shipped mixes file is valid")
    }

    pub fn load(path: &Path) -> Result<MixBook, MixError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| MixError {
            file: file.clone(),
            message: format!("cannot read the mixes file: {e}"),
        })?;
        MixBook::parse(&text, &file)
    }

    pub fn parse(text: &str, file: &str) -> Result<MixBook, MixError> {
        let err = |message: String| MixError {
            file: file.to_string(),
            message,
        };
        let mixes: BTreeMap<String, Mix> =
            toml::from_str(text).map_err(|e| err(e.to_string().trim_end().to_string()))?;
        if mixes.is_empty() {
            return Err(err("no mix: expected at least one [NAME] table".into()));
        }
        for (name, m) in &mixes {
            m.validate(name).map_err(err)?;
        }
        Ok(MixBook {
            file: file.to_string(),
            mixes,
        })
    }

    pub fn get(&self, name: &str) -> Result<NamedMix, MixError> {
        self.mixes
            .get(name)
            .map(|m| NamedMix {
                name: name.to_string(),
                mix: m.clone(),
            })
            .ok_or_else(|| MixError {
                file: self.file.clone(),
                message: format!(
                    "no mix named \"{name}\": expected one of {}",
                    self.mixes.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_mixes_have_table_values_and_densities() {
        let b = MixBook::shipped();
        let s1 = b.get("series1").unwrap().mix;
        let s2 = b.get("series2").unwrap().mix;
        assert!((s1.density() - 2322.3).abs() < 1e-9);
        assert!((s2.density() - 2338.5).abs() < 1e-9);
        assert_eq!(s2.restraint.a_pa, 1100.0);
        assert_eq!(s2.vgm.contact_angle_rad, 0.27);
        assert_eq!(s1.wall_slip.yield_stress_pa, 55.0);
        assert!(b
            .get("series3")
            .unwrap_err()
            .to_string()
            .contains("series1, series2"));
    }

    fn with(replace: (&str, &str)) -> String {
        SHIPPED_MIXES.replacen(replace.0, replace.1, 1)
    }

    #[test]
    fn bad_values_name_the_mix_and_key() {
        let cases = [
            (
                ("contact_angle_rad = 0.20", "contact_angle_rad = 1.7"),
                "mix \"series1\": vgm.contact_angle_rad",
            ),
            (
                ("viscosity_pa_s = 480.0", "viscosity_pa_s = -1.0"),
                "mix \"series1\": vgm.viscosity_pa_s",
            ),
            (
                ("yield_stress_pa = 55.0", "yield_stress_pa = -5.0"),
                "mix \"series1\": wall_slip.yield_stress_pa",
            ),
            (
                ("strain_limit = 0.52", "strain_limit = 0.0"),
                "mix \"series1\": restraint.strain_limit",
            ),
        ];
        for (rep, want) in cases {
            let e = MixBook::parse(&with(rep), "m.toml")
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("m.toml: ") && e.contains(want), "{e}");
        }
        // a missing key: the toml error names it
        let e = MixBook::parse(&with(("time_dependence = 0.28", "")), "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("time_dependence"), "{e}");
        // an unknown key
        let e = MixBook::parse(
            &with(("kappa_typo", "")).replace(
                "time_dependence = 0.3\n",
                "time_dependence = 0.3\nkappa = 1.0\n",
            ),
            "m.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("kappa"), "{e}");
    }
}
