//! From a verified peer certificate to who the peer is: the subject's `OU` is its role,
//! the `CN` its name. rustls has already checked the chain to the fleet CA, the validity
//! dates and the key usage; this only reads the subject.

use rustls::pki_types::CertificateDer;
use teleecho_protocol::Role;
use x509_parser::prelude::{FromDer, X509Certificate};

use crate::error::LinkError;

/// Longest peer name (certificate CN) accepted, bytes. Names travel in status messages,
/// whose text fields hold at most 256 bytes.
pub const MAX_NAME_LEN: usize = 64;

/// The peer as its certificate names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CertifiedPeer {
    /// The role from the subject's `OU`.
    pub role: Role,
    /// The subject's `CN`.
    pub name: String,
}

/// Reads role and name from the leaf certificate of a verified chain.
pub fn certified_peer(chain: &[CertificateDer<'_>]) -> Result<CertifiedPeer, LinkError> {
    let leaf = chain
        .first()
        .ok_or_else(|| LinkError::Certificate("no certificate presented".into()))?;
    let (_, cert) = X509Certificate::from_der(leaf.as_ref())
        .map_err(|e| LinkError::Certificate(format!("unparseable: {e}")))?;
    let subject = cert.subject();
    let units: Vec<&str> = subject
        .iter_organizational_unit()
        .filter_map(|ou| ou.as_str().ok())
        .collect();
    let role = match units.as_slice() {
        [unit] => Role::from_name(unit)
            .ok_or_else(|| LinkError::Certificate(format!("unknown role OU={unit}")))?,
        [] => return Err(LinkError::Certificate("subject has no OU role".into())),
        _ => {
            return Err(LinkError::Certificate(
                "subject has several OU roles".into(),
            ));
        }
    };
    let name = subject
        .iter_common_name()
        .next()
        .and_then(|cn| cn.as_str().ok())
        .ok_or_else(|| LinkError::Certificate("subject has no CN".into()))?
        .to_owned();
    if name.is_empty() || name.len() > MAX_NAME_LEN {
        return Err(LinkError::Certificate(format!(
            "CN must be 1 to {MAX_NAME_LEN} bytes, is {}",
            name.len()
        )));
    }
    Ok(CertifiedPeer { role, name })
}
