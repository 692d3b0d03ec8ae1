//! The keystore: a CA, and a key and a certificate for each identity of a system (rcgen), and
//! the check each process makes of its own files before it opens a session (x509-parser).

use std::io::Write;
use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair, KeyUsagePurpose,
    PublicKeyData,
};

use super::{identities, Identity, Keystore, CA, ROUTER};
use crate::error::{failed, invalid, BridgeError};
use crate::system::System;

/// What `zenoh-bridge keys` is told beyond the system.
#[derive(Debug, Clone)]
pub struct KeyOptions {
    /// More names or addresses the router answers on (beyond the system's `router` host and
    /// loopback).
    pub hosts: Vec<String>,
    /// Days the certificates are valid, from today.
    pub days: u32,
}

fn rcgen_error(e: rcgen::Error) -> BridgeError {
    failed!("cannot make a certificate: {e}")
}

/// Writes `bytes` into a new file readable by its owner only (a private key) or by anyone.
fn write_new(path: &Path, bytes: &[u8], private: bool) -> Result<(), BridgeError> {
    let mode = if private { 0o600 } else { 0o644 };
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .open(path)
        .map_err(|e| failed!("cannot write {}: {e}", path.display()))?;
    f.write_all(bytes).map_err(|e| failed!("cannot write {}: {e}", path.display()))
}

/// Today as (year, month, day), in UTC, from days since 1970-01-01 (Hinnant's civil calendar).
fn civil(days: i64) -> (i32, u8, u8) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u8;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u8;
    let year = (yoe + era * 400 + i64::from(month <= 2)) as i32;
    (year, month, day)
}

/// The names and addresses the router's certificate holds: the host of the system's `router`
/// endpoint, loopback, and `hosts`.
fn router_names(system: &System, hosts: &[String]) -> Vec<String> {
    let mut names: Vec<String> = vec!["localhost".into(), "127.0.0.1".into(), "::1".into()];
    if let Some(endpoint) = &system.router {
        let address = endpoint.split_once('/').map_or(endpoint.as_str(), |(_, a)| a);
        let host = address.rsplit_once(':').map_or(address, |(h, _)| h);
        names.push(host.trim_start_matches('[').trim_end_matches(']').to_string());
    }
    names.extend(hosts.iter().cloned());
    names.sort();
    names.dedup();
    names
}

/// Makes the keystore of `system` in `dir`: `ca.pem`, and `NAME.pem` and `NAME.key` for every
/// identity and the router. The keys are readable by their owner only; the CA's key is not
/// kept (a new keystore replaces the whole set). Returns the files written.
pub fn make_keystore(system: &System, dir: &Path, options: &KeyOptions) -> Result<Vec<PathBuf>, BridgeError> {
    if dir.join(CA).exists() {
        return Err(invalid!(
            "{} already holds a keystore ({CA}); remove it or choose another --out: a new CA would lock out \
             every host that has the old one",
            dir.display()
        ));
    }
    if std::fs::read_dir(dir).is_ok_and(|mut entries| entries.next().is_some()) {
        return Err(invalid!("{} is not empty: --out takes a new folder (or an empty one)", dir.display()));
    }
    if options.days == 0 {
        return Err(invalid!("--days 0: the certificates would never be valid"));
    }
    std::fs::create_dir_all(dir).map_err(|e| failed!("cannot make {}: {e}", dir.display()))?;
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700))
        .map_err(|e| failed!("cannot restrict {}: {e}", dir.display()))?;
    // A keystore is whole or absent: half of one would block the next attempt.
    write_all(system, dir, options).inspect_err(|_| {
        let _ = std::fs::remove_dir_all(dir);
    })
}

/// Writes the files of [`make_keystore`] into the empty folder `dir`.
fn write_all(system: &System, dir: &Path, options: &KeyOptions) -> Result<Vec<PathBuf>, BridgeError> {
    let today = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_err(|e| failed!("the clock is before 1970: {e}"))?
        .as_secs() as i64
        / 86_400;
    let date = |days: i64| {
        let (y, m, d) = civil(days);
        rcgen::date_time_ymd(y, m, d)
    };
    // From yesterday, so a host whose clock is a little behind accepts them too.
    let (not_before, not_after) = (date(today - 1), date(today + i64::from(options.days)));

    let mut ca = CertificateParams::new(Vec::new()).map_err(rcgen_error)?;
    ca.distinguished_name.push(DnType::CommonName, format!("{} CA", system.prefix));
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign, KeyUsagePurpose::DigitalSignature];
    (ca.not_before, ca.not_after) = (not_before, not_after);
    let ca_key = KeyPair::generate().map_err(rcgen_error)?;
    let ca_cert = ca.self_signed(&ca_key).map_err(rcgen_error)?;
    let mut written = vec![dir.join(CA)];
    write_new(&written[0], ca_cert.pem().as_bytes(), false)?;
    let issuer = Issuer::new(ca, ca_key);

    let mut all = identities(system);
    all.push(Identity::router());
    let keystore = Keystore::at(dir);
    for id in &all {
        let router = id.name == ROUTER;
        let names = if router { router_names(system, &options.hosts) } else { Vec::new() };
        let mut p = CertificateParams::new(names).map_err(rcgen_error)?;
        p.distinguished_name.push(DnType::CommonName, id.name.clone());
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = match router {
            true => vec![ExtendedKeyUsagePurpose::ServerAuth, ExtendedKeyUsagePurpose::ClientAuth],
            false => vec![ExtendedKeyUsagePurpose::ClientAuth],
        };
        p.use_authority_key_identifier_extension = true;
        (p.not_before, p.not_after) = (not_before, not_after);
        let key = KeyPair::generate().map_err(rcgen_error)?;
        let cert = p.signed_by(&key, &issuer).map_err(rcgen_error)?;
        let (cert_path, key_path) = (keystore.certificate(id), keystore.key(id));
        write_new(&cert_path, cert.pem().as_bytes(), false)?;
        write_new(&key_path, key.serialize_pem().as_bytes(), true)?;
        written.extend([cert_path, key_path]);
    }
    Ok(written)
}

fn read(path: &Path, what: &str) -> Result<Vec<u8>, BridgeError> {
    std::fs::read(path).map_err(|e| invalid!("the keystore has no {what} {}: {e}", path.display()))
}

/// See [`Keystore::check`].
pub fn check(keystore: &Keystore, system: &System, id: &Identity) -> Result<(), BridgeError> {
    use x509_parser::pem::parse_x509_pem;
    let (ca_path, cert_path, key_path) = (keystore.dir.join(CA), keystore.certificate(id), keystore.key(id));
    let (ca_pem, cert_pem) =
        (read(&ca_path, "CA certificate")?, read(&cert_path, &format!("certificate for {}", id.name))?);
    let key_pem = read(&key_path, &format!("key for {}", id.name))?;
    let show = |p: &Path| p.display().to_string();
    let parse_pem = |bytes: &[u8], path: &Path| {
        parse_x509_pem(bytes).map(|(_, pem)| pem).map_err(|e| invalid!("{} is not a PEM certificate: {e}", show(path)))
    };
    let (ca_pem, cert_pem) = (parse_pem(&ca_pem, &ca_path)?, parse_pem(&cert_pem, &cert_path)?);
    let ca = ca_pem.parse_x509().map_err(|e| invalid!("{}: {e}", show(&ca_path)))?;
    let cert = cert_pem.parse_x509().map_err(|e| invalid!("{}: {e}", show(&cert_path)))?;
    let name = cert.subject().iter_common_name().next().and_then(|cn| cn.as_str().ok()).unwrap_or_default();
    if name != id.name {
        let known = identities(system).iter().any(|i| i.name == name) || name == ROUTER;
        return Err(match known {
            true => invalid!("{} is the certificate of `{name}`, not of `{}`", show(&cert_path), id.name),
            false => invalid!(
                "{} names `{name}`, which is no process of this system: the keystore was made for another system",
                show(&cert_path)
            ),
        });
    }
    if cert.verify_signature(Some(ca.public_key())).is_err() {
        return Err(invalid!(
            "{} was not signed by this keystore's CA ({}): it comes from another keystore",
            show(&cert_path),
            show(&ca_path)
        ));
    }
    if !cert.validity().is_valid() {
        return Err(invalid!(
            "{} is valid from {} to {}, not today: make a new keystore with `zenoh-bridge keys`",
            show(&cert_path),
            cert.validity().not_before,
            cert.validity().not_after
        ));
    }
    let text = String::from_utf8_lossy(&key_pem);
    let key = KeyPair::from_pem(&text).map_err(|e| invalid!("{} is not a private key: {e}", show(&key_path)))?;
    if key.subject_public_key_info() != cert.public_key().raw {
        return Err(invalid!("{} is not the key of {}", show(&key_path), show(&cert_path)));
    }
    let mode = std::fs::metadata(&key_path).map(|m| m.permissions().mode() & 0o777).unwrap_or(0o600);
    if mode & 0o077 != 0 {
        return Err(invalid!("{} can be read by others (mode {mode:o}): `chmod 600` it", show(&key_path)));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::civil;

    #[test]
    fn days_since_1970_are_calendar_dates() {
        assert_eq!(civil(0), (1970, 1, 1));
        assert_eq!(civil(59), (1970, 3, 1));
        assert_eq!(civil(11_016), (2000, 2, 29));
        assert_eq!(civil(20_812), (2026, 12, 25));
        assert_eq!(civil(-1), (1969, 12, 31));
    }
}
