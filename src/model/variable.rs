//! The names of what spinelab reports: one type for the metric, curve and
//! signal names, so that the trial stage, the figures, the synthetic
//! generator and the table patterns cannot spell them differently.
//!
//! | variable | text | unit |
//! |---|---|---|
//! | [`Variable::CycleDuration`] | `cycle_duration_s` | s |
//! | [`Variable::PeakPctMvc`] | `peak_pct_mvc_<muscle>` | %MVC |
//! | [`Variable::PeakTime`] | `peak_time_s_<muscle>` | s |
//! | [`Variable::MeanPctMvc`] | `mean_pct_mvc_<muscle>` | %MVC |
//! | [`Variable::Mdf`], [`Variable::Mnf`] | `mdf_hz_<muscle>`, `mnf_hz_<muscle>` | Hz |
//! | [`Variable::PeakAngle`], [`Variable::RangeAngle`] | `peak_<angle>_deg`, `range_<angle>_deg` | deg |
//! | [`Variable::PeakTorque`] | `peak_tau_<joint>_nm` | N m |
//! | [`Variable::Clbl`] | `clbl_<joint>_nms` | N m s |
//! | curves: [`Variable::Angle`], [`Variable::PctMvc`], [`Variable::Torque`] | `<angle>_deg`, `<muscle>_pct_mvc`, `tau_<joint>_nm` | deg, %MVC, N m |
//! | signals: [`Variable::Time`], [`Variable::SegmentAngle`], [`Variable::Envelope`] | `time_s`, `q_<segment>_rad`, `<muscle>_envelope_v` | s, rad, V |
//! | [`Variable::CciWinter`], [`Variable::CciRudolph`] | `cci_winter_<a>_<b>`, `cci_rudolph_<a>_<b>` | %, %MVC |
//! | curves: [`Variable::Cocontraction`], [`Variable::CocontractionWinter`] | `cci_<a>_<b>_pct_mvc`, `cciw_<a>_<b>_pct` | %MVC, % |
//! | [`Variable::Frr`], [`Variable::FrpPresent`] | `frr_<muscle>`, `frp_present_<muscle>` | 1 |
//! | [`Variable::SilenceOnsetAngle`], [`Variable::SilenceEndAngle`] | `silence_onset_<muscle>_<angle>_deg`, `silence_end_…_deg` | deg |
//! | [`Variable::SilenceOnsetPct`], [`Variable::SilenceEndPct`] | `silence_onset_pct_<muscle>`, `silence_end_pct_<muscle>` | % |
//! | [`Variable::LumbarShare`] | `lumbar_share_<p>pct` | % |
//! | curve: [`Variable::LumbarShareCurve`] | `share_<lumbar>_pct` | % |
//! | curves, signals: [`Variable::ExoForce`], [`Variable::ExoMoment`] | `exo_<pad>_n` (chest, back), `exo_moment_<joint>_nm` | N, N m |
//! | curves, signals: [`Variable::Compression`], [`Variable::Shear`], [`Variable::Idp`] | `compression_<level>_n`, `shear_<level>_n`, `idp_<level>_mpa` | N, N, MPa |
//! | [`Variable::PeakExoForce`], [`Variable::PeakExoMoment`] | `peak_exo_<pad>_n`, `peak_exo_moment_<joint>_nm` | N, N m |
//! | [`Variable::PeakCompression`], [`Variable::MeanCompression`], [`Variable::CumCompression`] | `peak_compression_<level>_n`, `mean_…_n`, `cum_compression_<level>_ns` | N, N, N s |
//! | [`Variable::PeakShear`], [`Variable::PeakIdp`] | `peak_shear_<level>_n`, `peak_idp_<level>_mpa` | N, MPa |
//! | [`Variable::SensPeakTorque`], [`Variable::SensPeakCompression`] | `sens_peak_tau_<joint>_<shift>_nm`, `sens_peak_compression_<level>_<shift>_n` (shift `ventral2cm`, `dorsal2cm`) | N m, N |
//!
//! [`FromStr`] reads the text back (metric names first, so `peak_trunk_deg` is
//! the peak of the trunk angle, not a curve of an angle named `peak_trunk`).

use std::fmt;
use std::str::FromStr;

/// A reported quantity of a muscle, angle, joint or segment.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Variable {
    /// Duration of a cycle.
    CycleDuration,
    /// Peak of the %MVC envelope.
    PeakPctMvc(String),
    /// Time of that peak.
    PeakTime(String),
    /// Mean of the %MVC envelope.
    MeanPctMvc(String),
    /// Median power frequency.
    Mdf(String),
    /// Mean power frequency.
    Mnf(String),
    /// Peak of an angle.
    PeakAngle(String),
    /// Range (max − min) of an angle.
    RangeAngle(String),
    /// Peak joint torque.
    PeakTorque(String),
    /// Cumulative load: the integral of |τ| over time.
    Clbl(String),
    /// An angle curve.
    Angle(String),
    /// A %MVC curve.
    PctMvc(String),
    /// A joint torque curve.
    Torque(String),
    /// Time.
    Time,
    /// A segment's angle from the horizontal.
    SegmentAngle(String),
    /// The EMG envelope in volts.
    Envelope(String),
    /// Winter's co-contraction index of a muscle pair `<a>_<b>`.
    CciWinter(String),
    /// Rudolph's co-contraction index of a pair, averaged over the window.
    CciRudolph(String),
    /// Rudolph's index of a pair as a curve.
    Cocontraction(String),
    /// Winter's index of a pair per sample, as a curve.
    CocontractionWinter(String),
    /// Flexion–relaxation ratio of a muscle.
    Frr(String),
    /// 1 when a cycle shows myoelectric silence of the muscle, else 0.
    FrpPresent(String),
    /// The angle `<muscle>_<angle>` at the silence's onset.
    SilenceOnsetAngle(String),
    /// The angle `<muscle>_<angle>` at its cessation.
    SilenceEndAngle(String),
    /// The cycle % of the onset.
    SilenceOnsetPct(String),
    /// The cycle % of the cessation.
    SilenceEndPct(String),
    /// The lumbar share of trunk flexion at `<p>` % of it.
    LumbarShare(String),
    /// The lumbar share of trunk flexion, `100 lumbar / trunk`, as a curve
    /// (its subject names the lumbar angle).
    LumbarShareCurve(String),
    /// An exoskeleton pad's traction (`chest`, `back`), N.
    ExoForce(String),
    /// The exoskeleton's moment about a joint, N m.
    ExoMoment(String),
    /// Disc compression at a level, N.
    Compression(String),
    /// Disc shear at a level, N.
    Shear(String),
    /// Intradiscal pressure at a level, MPa.
    Idp(String),
    /// Peak pad traction, N.
    PeakExoForce(String),
    /// Peak exoskeleton moment, N m.
    PeakExoMoment(String),
    /// Peak disc compression, N.
    PeakCompression(String),
    /// Mean disc compression, N.
    MeanCompression(String),
    /// Cumulative disc compression ∫C dt, N s.
    CumCompression(String),
    /// Peak disc shear (largest magnitude, signed), N.
    PeakShear(String),
    /// Peak intradiscal pressure, MPa.
    PeakIdp(String),
    /// Peak base torque with the base moved (`<joint>_<shift>`), N m.
    SensPeakTorque(String),
    /// Peak compression with the base moved (`<level>_<shift>`), N.
    SensPeakCompression(String),
}

use Variable as V;

/// (prefix, suffix, constructor) of the named variables, in parse order:
/// metrics before curves and signals.
type Ctor = fn(String) -> Variable;
const NAMED: [(&str, &str, Ctor); 40] = [
    ("sens_peak_tau_", "_nm", V::SensPeakTorque),
    ("sens_peak_compression_", "_n", V::SensPeakCompression),
    ("peak_exo_moment_", "_nm", V::PeakExoMoment),
    ("peak_exo_", "_n", V::PeakExoForce),
    ("peak_compression_", "_n", V::PeakCompression),
    ("mean_compression_", "_n", V::MeanCompression),
    ("cum_compression_", "_ns", V::CumCompression),
    ("peak_shear_", "_n", V::PeakShear),
    ("peak_idp_", "_mpa", V::PeakIdp),
    ("exo_moment_", "_nm", V::ExoMoment),
    ("exo_", "_n", V::ExoForce),
    ("compression_", "_n", V::Compression),
    ("shear_", "_n", V::Shear),
    ("idp_", "_mpa", V::Idp),
    ("share_", "_pct", V::LumbarShareCurve),
    ("cciw_", "_pct", V::CocontractionWinter),
    ("lumbar_share_", "pct", V::LumbarShare),
    ("frr_", "", V::Frr),
    ("frp_present_", "", V::FrpPresent),
    ("silence_onset_pct_", "", V::SilenceOnsetPct),
    ("silence_end_pct_", "", V::SilenceEndPct),
    ("silence_onset_", "_deg", V::SilenceOnsetAngle),
    ("silence_end_", "_deg", V::SilenceEndAngle),
    ("cci_winter_", "", V::CciWinter),
    ("cci_rudolph_", "", V::CciRudolph),
    ("cci_", "_pct_mvc", V::Cocontraction),
    ("peak_pct_mvc_", "", V::PeakPctMvc),
    ("peak_time_s_", "", V::PeakTime),
    ("mean_pct_mvc_", "", V::MeanPctMvc),
    ("mdf_hz_", "", V::Mdf),
    ("mnf_hz_", "", V::Mnf),
    ("peak_tau_", "_nm", V::PeakTorque),
    ("clbl_", "_nms", V::Clbl),
    ("peak_", "_deg", V::PeakAngle),
    ("range_", "_deg", V::RangeAngle),
    ("tau_", "_nm", V::Torque),
    ("q_", "_rad", V::SegmentAngle),
    ("", "_envelope_v", V::Envelope),
    ("", "_pct_mvc", V::PctMvc),
    ("", "_deg", V::Angle),
];

impl Variable {
    /// The unit written beside the value.
    pub fn unit(&self) -> &'static str {
        match self {
            V::CycleDuration | V::PeakTime(_) | V::Time => "s",
            V::PeakPctMvc(_) | V::MeanPctMvc(_) | V::PctMvc(_) => "%MVC",
            V::CciRudolph(_) | V::Cocontraction(_) => "%MVC",
            V::CciWinter(_)
            | V::CocontractionWinter(_)
            | V::SilenceOnsetPct(_)
            | V::SilenceEndPct(_)
            | V::LumbarShare(_)
            | V::LumbarShareCurve(_) => "%",
            V::Frr(_) | V::FrpPresent(_) => "1",
            V::SilenceOnsetAngle(_) | V::SilenceEndAngle(_) => "deg",
            V::Mdf(_) | V::Mnf(_) => "Hz",
            V::PeakAngle(_) | V::RangeAngle(_) | V::Angle(_) => "deg",
            V::PeakTorque(_) | V::Torque(_) => "N m",
            V::Clbl(_) => "N m s",
            V::SegmentAngle(_) => "rad",
            V::Envelope(_) => "V",
            V::ExoForce(_)
            | V::Compression(_)
            | V::Shear(_)
            | V::PeakExoForce(_)
            | V::PeakCompression(_)
            | V::MeanCompression(_)
            | V::PeakShear(_)
            | V::SensPeakCompression(_) => "N",
            V::ExoMoment(_) | V::PeakExoMoment(_) | V::SensPeakTorque(_) => "N m",
            V::Idp(_) | V::PeakIdp(_) => "MPa",
            V::CumCompression(_) => "N s",
        }
    }

    /// Whether it is a 0/1 outcome per cycle (whose subject means are
    /// proportions, tested by the exact sign test, not the t-test).
    pub fn is_binary(&self) -> bool {
        matches!(self, V::FrpPresent(_))
    }

    /// The muscle, angle, joint or segment it is of (`None` for time and
    /// cycle duration).
    pub fn subject(&self) -> Option<&str> {
        match self {
            V::CycleDuration | V::Time => None,
            V::PeakPctMvc(s)
            | V::PeakTime(s)
            | V::MeanPctMvc(s)
            | V::Mdf(s)
            | V::Mnf(s)
            | V::PeakAngle(s)
            | V::RangeAngle(s)
            | V::PeakTorque(s)
            | V::Clbl(s)
            | V::Angle(s)
            | V::PctMvc(s)
            | V::Torque(s)
            | V::SegmentAngle(s)
            | V::Envelope(s)
            | V::CciWinter(s)
            | V::CciRudolph(s)
            | V::Cocontraction(s)
            | V::CocontractionWinter(s)
            | V::Frr(s)
            | V::FrpPresent(s)
            | V::SilenceOnsetAngle(s)
            | V::SilenceEndAngle(s)
            | V::SilenceOnsetPct(s)
            | V::SilenceEndPct(s)
            | V::LumbarShare(s)
            | V::LumbarShareCurve(s)
            | V::ExoForce(s)
            | V::ExoMoment(s)
            | V::Compression(s)
            | V::Shear(s)
            | V::Idp(s)
            | V::PeakExoForce(s)
            | V::PeakExoMoment(s)
            | V::PeakCompression(s)
            | V::MeanCompression(s)
            | V::CumCompression(s)
            | V::PeakShear(s)
            | V::PeakIdp(s)
            | V::SensPeakTorque(s)
            | V::SensPeakCompression(s) => Some(s),
        }
    }

    fn affixes(&self) -> (&'static str, &'static str) {
        let probe = self.subject().map(|_| {
            NAMED
                .iter()
                .find(|(_, _, ctor)| {
                    std::mem::discriminant(&ctor(String::new())) == std::mem::discriminant(self)
                })
                .map(|&(p, s, _)| (p, s))
                .expect("every named variable has affixes")
        });
        probe.unwrap_or(("", ""))
    }
}

impl fmt::Display for Variable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            V::CycleDuration => f.write_str("cycle_duration_s"),
            V::Time => f.write_str("time_s"),
            other => {
                let (prefix, suffix) = other.affixes();
                let name = other.subject().unwrap_or_default();
                write!(f, "{prefix}{name}{suffix}")
            }
        }
    }
}

/// A name that is not one of the [`Variable`]s.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{0}` is not a spinelab variable name (e.g. peak_pct_mvc_LES, peak_trunk_deg, peak_tau_L5_nm)"
)]
pub struct UnknownVariable(pub String);

impl FromStr for Variable {
    type Err = UnknownVariable;
    fn from_str(s: &str) -> Result<Variable, UnknownVariable> {
        match s {
            "cycle_duration_s" => return Ok(V::CycleDuration),
            "time_s" => return Ok(V::Time),
            _ => {}
        }
        for (prefix, suffix, ctor) in NAMED {
            if let Some(name) = s
                .strip_prefix(prefix)
                .and_then(|r| r.strip_suffix(suffix))
                .filter(|n| !n.is_empty())
            {
                return Ok(ctor(name.to_string()));
            }
        }
        Err(UnknownVariable(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(name: &str) -> Vec<Variable> {
        let mut v: Vec<Variable> = NAMED.iter().map(|(_, _, c)| c(name.into())).collect();
        v.push(V::CycleDuration);
        v.push(V::Time);
        v
    }

    #[test]
    fn names_are_the_published_ones() {
        assert_eq!(V::PeakPctMvc("LES".into()).to_string(), "peak_pct_mvc_LES");
        assert_eq!(V::PeakTorque("L5".into()).to_string(), "peak_tau_L5_nm");
        assert_eq!(V::Clbl("L5".into()).to_string(), "clbl_L5_nms");
        assert_eq!(V::PeakAngle("trunk".into()).to_string(), "peak_trunk_deg");
        assert_eq!(V::PctMvc("RA".into()).to_string(), "RA_pct_mvc");
        assert_eq!(V::Envelope("RA".into()).to_string(), "RA_envelope_v");
        assert_eq!(V::SegmentAngle("lumbar".into()).to_string(), "q_lumbar_rad");
        assert_eq!(V::Mdf("TES".into()).unit(), "Hz");
    }

    #[test]
    fn every_variable_reads_back_as_itself() {
        for name in ["LES", "trunk", "L5", "thorax_hat", "a_deg", "x"] {
            for v in all(name) {
                let text = v.to_string();
                assert_eq!(text.parse::<Variable>(), Ok(v.clone()), "{text}");
            }
        }
    }

    #[test]
    fn metric_names_win_over_curve_names() {
        assert_eq!("peak_trunk_deg".parse(), Ok(V::PeakAngle("trunk".into())));
        assert_eq!("peak_tau_L5_nm".parse(), Ok(V::PeakTorque("L5".into())));
        assert_eq!("tau_L5_nm".parse(), Ok(V::Torque("L5".into())));
        assert!("_deg".parse::<Variable>().is_err());
        assert!("elbow".parse::<Variable>().is_err());
    }
}
