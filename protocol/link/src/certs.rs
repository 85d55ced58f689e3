//! The fleet's certificates: one CA per fleet, and ambulance, console and observer
//! identities it signs. The subject's `OU` is the role, the `CN` the peer's name.
//!
//! Files in a certificate directory (`teleecho-master certs --out DIR` writes them all;
//! copy `ca.crt` plus one identity to each machine):
//!
//! | file | what |
//! |---|---|
//! | `ca.crt` | the fleet CA certificate, trusted by everyone |
//! | `ca.key` | the CA's key: keep it off the ambulances and consoles |
//! | `ambulance.crt`, `ambulance.key` | the ambulance agent's identity (server) |
//! | `console.crt`, `console.key` | a console that may command (client) |
//! | `observer.crt`, `observer.key` | a console that may only watch (client) |

use std::path::{Path, PathBuf};

use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    Issuer, KeyPair, KeyUsagePurpose,
};
use rustls::pki_types::{CertificateDer, PrivateKeyDer, PrivatePkcs8KeyDer};
use teleecho_protocol::Role;
use time::OffsetDateTime;

use crate::error::LinkError;
use crate::tls::Identity;

/// Longest validity a certificate may be given, days (ten years).
pub const MAX_DAYS: i64 = 3660;

/// The organisation name every fleet certificate carries.
const ORGANISATION: &str = "TeleEcho fleet";

/// A fleet CA able to issue identities.
pub struct CertificateAuthority {
    issuer: Issuer<'static, KeyPair>,
    cert_der: CertificateDer<'static>,
    cert_pem: String,
    key_pem: String,
}

/// What to put in a new identity certificate.
#[derive(Debug, Clone)]
pub struct IdentityRequest {
    /// The role (the subject's `OU`).
    pub role: Role,
    /// The peer's name (the subject's `CN`; for an ambulance also its DNS name, which
    /// consoles verify).
    pub name: String,
    /// Start of validity.
    pub not_before: OffsetDateTime,
    /// End of validity.
    pub not_after: OffsetDateTime,
}

impl IdentityRequest {
    /// A request valid from an hour ago for `days` days (clamped to 1..=[`MAX_DAYS`]).
    pub fn valid_for_days(role: Role, name: &str, days: i64) -> IdentityRequest {
        let days = days.clamp(1, MAX_DAYS);
        let now = OffsetDateTime::now_utc();
        IdentityRequest {
            role,
            name: name.to_owned(),
            not_before: now - time::Duration::hours(1),
            not_after: now + time::Duration::days(days),
        }
    }
}

/// A signed identity, as PEM text and as DER.
#[derive(Debug, Clone)]
pub struct IssuedIdentity {
    /// Its role.
    pub role: Role,
    /// Its name.
    pub name: String,
    /// The certificate, PEM.
    pub cert_pem: String,
    /// The private key (PKCS#8), PEM.
    pub key_pem: String,
    cert_der: CertificateDer<'static>,
    key_der: Vec<u8>,
}

impl IssuedIdentity {
    /// The identity for a TLS configuration.
    pub fn identity(&self) -> Identity {
        Identity {
            chain: vec![self.cert_der.clone()],
            key: PrivateKeyDer::Pkcs8(PrivatePkcs8KeyDer::from(self.key_der.clone())),
        }
    }
}

impl CertificateAuthority {
    /// A new CA for the fleet `fleet`, valid for `days` days (clamped to 1..=[`MAX_DAYS`]).
    pub fn generate(fleet: &str, days: i64) -> Result<CertificateAuthority, LinkError> {
        let days = days.clamp(1, MAX_DAYS);
        let mut params = CertificateParams::new(Vec::<String>::new())?;
        params.distinguished_name = distinguished_name(&format!("{fleet} CA"), None);
        params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
        params.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        let now = OffsetDateTime::now_utc();
        params.not_before = now - time::Duration::hours(1);
        params.not_after = now + time::Duration::days(days);
        let key = KeyPair::generate()?;
        let cert = params.self_signed(&key)?;
        let key_pem = key.serialize_pem();
        Ok(CertificateAuthority {
            cert_der: cert.der().clone(),
            cert_pem: cert.pem(),
            key_pem,
            issuer: Issuer::new(params, key),
        })
    }

    /// The CA certificate, DER (what every peer trusts).
    pub fn cert_der(&self) -> CertificateDer<'static> {
        self.cert_der.clone()
    }

    /// Signs a new identity.
    pub fn issue(&self, request: &IdentityRequest) -> Result<IssuedIdentity, LinkError> {
        let name = &request.name;
        let valid_name = !name.is_empty()
            && name.len() <= crate::identity::MAX_NAME_LEN
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '.');
        if !valid_name {
            return Err(LinkError::Certificate(format!(
                "name {name:?}: use 1 to {} letters, digits, '-' or '.'",
                crate::identity::MAX_NAME_LEN
            )));
        }
        let names = match request.role {
            Role::Ambulance => vec![request.name.clone()],
            Role::Console | Role::Observer => Vec::new(),
        };
        let mut params = CertificateParams::new(names)?;
        params.distinguished_name = distinguished_name(&request.name, Some(request.role));
        params.is_ca = IsCa::ExplicitNoCa;
        params.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        // The extended key usage separates servers from clients: a console certificate
        // cannot pose as an ambulance and vice versa.
        params.extended_key_usages = vec![match request.role {
            Role::Ambulance => ExtendedKeyUsagePurpose::ServerAuth,
            Role::Console | Role::Observer => ExtendedKeyUsagePurpose::ClientAuth,
        }];
        params.not_before = request.not_before;
        params.not_after = request.not_after;
        let key = KeyPair::generate()?;
        let cert = params.signed_by(&key, &self.issuer)?;
        Ok(IssuedIdentity {
            role: request.role,
            name: request.name.clone(),
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
            cert_der: cert.der().clone(),
            key_der: key.serialize_der(),
        })
    }
}

fn distinguished_name(common_name: &str, role: Option<Role>) -> DistinguishedName {
    let mut name = DistinguishedName::new();
    name.push(DnType::OrganizationName, ORGANISATION);
    if let Some(role) = role {
        name.push(DnType::OrganizationalUnitName, role.as_str());
    }
    name.push(DnType::CommonName, common_name);
    name
}

/// A certificate directory (see the module docs for its files).
#[derive(Debug, Clone)]
pub struct FleetFiles {
    dir: PathBuf,
}

impl FleetFiles {
    /// The directory `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> FleetFiles {
        FleetFiles { dir: dir.into() }
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Creates a fleet CA and one identity per role, and writes them all. Keys are written
    /// readable by the owner only.
    pub fn create(
        &self,
        fleet: &str,
        ambulance: &str,
        console: &str,
        observer: &str,
        days: i64,
    ) -> Result<(), LinkError> {
        let ca = CertificateAuthority::generate(fleet, days)?;
        std::fs::create_dir_all(&self.dir).map_err(|source| LinkError::Write {
            path: self.dir.clone(),
            source,
        })?;
        self.write("ca.crt", &ca.cert_pem, false)?;
        self.write("ca.key", &ca.key_pem, true)?;
        for (role, name) in [
            (Role::Ambulance, ambulance),
            (Role::Console, console),
            (Role::Observer, observer),
        ] {
            let issued = ca.issue(&IdentityRequest::valid_for_days(role, name, days))?;
            self.write(&format!("{role}.crt"), &issued.cert_pem, false)?;
            self.write(&format!("{role}.key"), &issued.key_pem, true)?;
        }
        Ok(())
    }

    /// The fleet CA certificate from `ca.crt`.
    pub fn ca(&self) -> Result<CertificateDer<'static>, LinkError> {
        let path = self.dir.join("ca.crt");
        let text = read(&path)?;
        rustls_pemfile::certs(&mut text.as_bytes())
            .next()
            .and_then(Result::ok)
            .ok_or(LinkError::NoPem {
                path,
                what: "certificate",
            })
    }

    /// The identity in `<stem>.crt` and `<stem>.key` (stem: `ambulance`, `console`, ...).
    pub fn identity(&self, stem: &str) -> Result<Identity, LinkError> {
        let cert_path = self.dir.join(format!("{stem}.crt"));
        let key_path = self.dir.join(format!("{stem}.key"));
        let cert_text = read(&cert_path)?;
        let chain: Vec<CertificateDer<'static>> = rustls_pemfile::certs(&mut cert_text.as_bytes())
            .filter_map(Result::ok)
            .collect();
        if chain.is_empty() {
            return Err(LinkError::NoPem {
                path: cert_path,
                what: "certificate",
            });
        }
        let key_text = read(&key_path)?;
        let key = rustls_pemfile::private_key(&mut key_text.as_bytes())
            .ok()
            .flatten()
            .ok_or(LinkError::NoPem {
                path: key_path,
                what: "private key",
            })?;
        Ok(Identity { chain, key })
    }

    fn write(&self, file: &str, contents: &str, secret: bool) -> Result<(), LinkError> {
        use std::io::Write;
        let path = self.dir.join(file);
        let result = create(&path, secret).and_then(|mut f| f.write_all(contents.as_bytes()));
        result.map_err(|source| LinkError::Write { path, source })
    }
}

fn read(path: &Path) -> Result<String, LinkError> {
    std::fs::read_to_string(path).map_err(|source| LinkError::Read {
        path: path.to_owned(),
        source,
    })
}

/// Creates (or truncates) a file; secrets are created readable by the owner only, so a
/// key is never readable by others, not even briefly.
#[cfg(unix)]
fn create(path: &Path, secret: bool) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
    let mode = if secret { 0o600 } else { 0o644 };
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(mode)
        .open(path)?;
    // An existing file keeps its old mode through open(); set it explicitly.
    file.set_permissions(std::fs::Permissions::from_mode(mode))?;
    Ok(file)
}

#[cfg(not(unix))]
fn create(path: &Path, _secret: bool) -> std::io::Result<std::fs::File> {
    std::fs::File::create(path)
}
