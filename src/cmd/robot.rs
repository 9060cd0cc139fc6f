//! `rtbot robot info FILE [--tip LINK]`: what the stack makes of a robot file: the
//! chain (joint names, kinds, axes, limits), the joints locked off the chain and where
//! their mass went, the total mass and the model hash.

use anyhow::{Context, Result};
use robot::model::JointKind;
use robot::spec::RobotSpec;
use robot::{Chain, DofVisitor, Model};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Options of `rtbot robot`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub what: What,
}

/// What to show.
#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// The chain, the locked joints, the mass and the model hash of a robot file.
    Info(InfoArgs),
}

/// Options of `rtbot robot info`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// Robot file (TOML or URDF).
    pub file: PathBuf,
    /// URDF only: the link that ends the chain (default: the only leaf, or the leaf
    /// with the most movable joints).
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
}

/// Run `rtbot robot`.
pub fn run(a: Args) -> Result<()> {
    match a.what {
        What::Info(i) => {
            let spec = load(&i.file, i.tip.as_deref())?;
            print!("{}", info(&spec, &i.file.display().to_string())?);
            Ok(())
        }
    }
}

/// Read and parse a robot file (TOML or URDF by extension), to `tip` for a URDF.
pub fn load(path: &Path, tip: Option<&str>) -> Result<RobotSpec> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading robot file {}", path.display()))?;
    Ok(RobotSpec::parse_with_tip(&text, &path.display().to_string(), tip)?)
}

struct Hash;

impl DofVisitor for Hash {
    type Output = (u64, f64);
    fn visit<const N: usize>(self, m: Model<N>) -> (u64, f64) {
        (m.hash, m.total_mass_kg())
    }
}

fn units(k: JointKind) -> (&'static str, &'static str, &'static str) {
    match k {
        JointKind::Revolute => ("rad", "rad/s", "N m"),
        JointKind::Prismatic => ("m", "m/s", "N"),
    }
}

/// The report for `spec`, read from `file`.
pub fn info(spec: &RobotSpec, file: &str) -> Result<String> {
    let c: &Chain = &spec.chain;
    let i = &spec.info;
    let (hash, mass) = robot::dispatch(c.clone(), Hash)?;
    let mut s = String::new();
    let _ = writeln!(s, "robot `{}` ({file})", c.name);
    let _ = writeln!(s, "base frame: link `{}`; tip (tool) frame: link `{}`", i.root, i.tip);
    let _ = writeln!(s, "chain: {} movable joints, root to tip (the joint order of eval, plan and run)", c.dof());
    let _ = writeln!(
        s,
        "  #  {:<22} {:<11} {:<24} {:>12} {:>12} {:>12} {:>10}",
        "joint", "kind", "axis (joint frame)", "lower", "upper", "velocity", "effort"
    );
    for (k, (j, ji)) in c.joints.iter().zip(&i.joints).enumerate() {
        let (p, v, e) = units(j.kind);
        let axis = format!("({:.4}, {:.4}, {:.4})", ji.axis.x, ji.axis.y, ji.axis.z);
        let lim = |x: f64| if x.is_finite() { format!("{x:.4} {p}") } else { "none".into() };
        let _ = writeln!(
            s,
            "  {:<2} {:<22} {:<11} {:<24} {:>12} {:>12} {:>12} {:>10}",
            k + 1,
            j.name,
            ji.kind,
            axis,
            lim(j.limit.lower_rad),
            lim(j.limit.upper_rad),
            format!("{:.4} {v}", j.limit.velocity_rad_s),
            format!("{:.4} {e}", j.limit.effort_nm)
        );
    }
    if i.locked.is_empty() {
        let _ = writeln!(s, "locked joints: none");
    } else {
        let _ = writeln!(
            s,
            "locked joints (off the chain; their links' mass is lumped into the chain link they hang from):"
        );
        for l in &i.locked {
            let into =
                l.into.as_ref().map_or("the fixed base (not in the dynamics)".to_string(), |b| format!("link `{b}`"));
            let unit = if l.kind.starts_with("prismatic") { "m" } else { "rad" };
            let _ = writeln!(
                s,
                "  {:<22} {:<20} locked at {:.4} {unit} ({}); carries {:.4} kg -> {into}",
                l.name, l.kind, l.value, l.why, l.mass_kg
            );
        }
    }
    let _ = writeln!(
        s,
        "mass: {mass:.4} kg moving with the chain; {:.4} kg fixed to the base (not in the dynamics); total {:.4} kg",
        i.base_mass_kg,
        mass + i.base_mass_kg
    );
    let g = c.gravity;
    let _ = writeln!(s, "gravity: ({}, {}, {}) m/s^2 in the base frame", g.x, g.y, g.z);
    let _ = writeln!(s, "model hash: {hash:#018x}");
    Ok(s)
}
