//! Certificates for a bridge network: one CA and one certificate per machine, whose
//! common name is the machine's name to the access control and whose subject alternative
//! names are the names and addresses peers connect to. For tests and labs; a site with
//! its own PKI uses its own files (`ca.pem`, `<name>.pem`, `<name>.key`).

use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};
use std::path::{Path, PathBuf};

/// A failure to make or write certificates.
#[derive(Debug, thiserror::Error)]
pub enum CertError {
    /// rcgen refused the parameters (a bad name, for instance).
    #[error("certificate for `{name}`: {message}")]
    Make {
        /// Which certificate.
        name: String,
        /// Why.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A machine name with characters other than letters, digits, `-`, `_`, `.`.
    #[error("machine name `{0}` is invalid: use letters, digits, `-`, `_` or `.`")]
    BadName(String),
}

/// One machine's certificate to make: its name (the common name) and the DNS names or IP
/// addresses it is reached at.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Machine {
    /// Common name, and the file stem of `<name>.pem` / `<name>.key`.
    pub name: String,
    /// Subject alternative names (DNS names or IP addresses).
    pub sans: Vec<String>,
}

impl Machine {
    /// Parse `NAME` or `NAME=SAN,SAN,...`.
    pub fn parse(s: &str) -> Result<Machine, CertError> {
        let (name, sans) = s.split_once('=').unwrap_or((s, ""));
        let ok = !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
        if !ok {
            return Err(CertError::BadName(name.to_string()));
        }
        let sans = sans.split(',').map(str::trim).filter(|x| !x.is_empty()).map(String::from).collect();
        Ok(Machine { name: name.to_string(), sans })
    }
}

fn write(path: &Path, text: &str) -> Result<(), CertError> {
    std::fs::write(path, text).map_err(|e| CertError::File { path: path.into(), message: e.to_string() })
}

fn make_err(name: &str) -> impl Fn(rcgen::Error) -> CertError + '_ {
    move |e| CertError::Make { name: name.to_string(), message: e.to_string() }
}

/// The CA of `dir` (`ca.pem`, `ca.key`), made if it does not exist yet.
fn ca(dir: &Path, ca_name: &str) -> Result<Issuer<'static, KeyPair>, CertError> {
    let (cert_p, key_p) = (dir.join("ca.pem"), dir.join("ca.key"));
    let read =
        |p: &Path| std::fs::read_to_string(p).map_err(|e| CertError::File { path: p.into(), message: e.to_string() });
    if cert_p.exists() && key_p.exists() {
        let key = KeyPair::from_pem(&read(&key_p)?).map_err(make_err("ca"))?;
        return Issuer::from_ca_cert_pem(&read(&cert_p)?, key).map_err(make_err("ca"));
    }
    let mut p = CertificateParams::new(Vec::<String>::new()).map_err(make_err("ca"))?;
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, ca_name);
    p.distinguished_name = dn;
    p.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    p.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
    let key = KeyPair::generate().map_err(make_err("ca"))?;
    let cert = p.self_signed(&key).map_err(make_err("ca"))?;
    write(&cert_p, &cert.pem())?;
    write(&key_p, &key.serialize_pem())?;
    Ok(Issuer::new(p, key))
}

/// Make (or reuse) the CA of `dir` and a certificate per machine, signed by it; returns
/// the files written. Each machine's certificate serves both to listen and to connect.
pub fn generate(dir: &Path, ca_name: &str, machines: &[Machine]) -> Result<Vec<PathBuf>, CertError> {
    std::fs::create_dir_all(dir).map_err(|e| CertError::File { path: dir.into(), message: e.to_string() })?;
    let issuer = ca(dir, ca_name)?;
    let mut files = vec![dir.join("ca.pem")];
    for m in machines {
        let mut p = CertificateParams::new(m.sans.clone()).map_err(make_err(&m.name))?;
        let mut dn = DistinguishedName::new();
        dn.push(DnType::CommonName, m.name.as_str());
        p.distinguished_name = dn;
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature, KeyUsagePurpose::KeyEncipherment];
        p.extended_key_usages = vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth];
        let key = KeyPair::generate().map_err(make_err(&m.name))?;
        let cert = p.signed_by(&key, &issuer).map_err(make_err(&m.name))?;
        let (c, k) = (dir.join(format!("{}.pem", m.name)), dir.join(format!("{}.key", m.name)));
        write(&c, &cert.pem())?;
        write(&k, &key.serialize_pem())?;
        files.push(c);
        files.push(k);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn machines_parse_and_bad_names_are_refused() {
        assert_eq!(
            Machine::parse("robot1=10.0.0.2,robot1.lab").unwrap(),
            Machine { name: "robot1".into(), sans: vec!["10.0.0.2".into(), "robot1.lab".into()] }
        );
        assert_eq!(Machine::parse("op").unwrap().sans, Vec::<String>::new());
        assert!(matches!(Machine::parse("a/b"), Err(CertError::BadName(_))));
        assert!(matches!(Machine::parse("=1.2.3.4"), Err(CertError::BadName(_))));
    }

    #[test]
    fn a_ca_and_signed_certificates_are_written_and_the_ca_is_reused() {
        let dir = std::env::temp_dir().join(format!("rtbot-certs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let files = generate(&dir, "test-ca", &[Machine::parse("a=127.0.0.1").unwrap()]).unwrap();
        assert_eq!(files.len(), 3);
        let ca1 = std::fs::read_to_string(dir.join("ca.pem")).unwrap();
        assert!(ca1.starts_with("-----BEGIN CERTIFICATE-----"));
        assert!(std::fs::read_to_string(dir.join("a.key")).unwrap().contains("PRIVATE KEY"));
        generate(&dir, "test-ca", &[Machine::parse("b").unwrap()]).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("ca.pem")).unwrap(), ca1, "the CA is kept");
        assert_ne!(std::fs::read(dir.join("a.pem")).unwrap(), std::fs::read(dir.join("b.pem")).unwrap());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
