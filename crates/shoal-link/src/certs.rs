//! A fleet's public-key infrastructure and the Zenoh configs that use it: one CA, per node a
//! key and a certificate whose common name (CN) is the node id, per node a client config (mTLS
//! to the router), and the router's config with an access-control policy — default deny, one
//! subject per node, matched on the certificate's CN (`docs/deploy.md`, `docs/protocol.md` §6).
//!
//! Pure: certificates and configs come back as text; `shoal certs` writes the files. Keys are
//! ECDSA P-256 (rcgen on ring, the crypto provider Zenoh's TLS link already links: no second
//! one). Roles come from the node id: `shore`, `tank`, `recorder` or `recorder-…` (read-only),
//! anything else is a vehicle.
//!
//! Zenoh's access control, as this policy relies on it (zenoh 1.10): flows are seen from the
//! router — `ingress` is what a node sends in, `egress` what the router passes out to it; a
//! rule applies to a message when the message's key is included in one of the rule's keys;
//! a denied message is dropped silently. Declarations travel too: every node must be allowed to
//! *receive* subscriber and queryable declarations (egress `declare_subscriber`,
//! `declare_queryable` on the whole fleet), or its publishers and queriers see no one to send
//! to. Those carry no data.

use std::fmt::Write as _;

use rcgen::{
    BasicConstraints, CertificateParams, DistinguishedName, DnType, ExtendedKeyUsagePurpose, IsCa,
    Issuer, KeyPair, KeyUsagePurpose, SanType,
};
use shoal_msgs::id::{FleetId, VehicleId};

/// Days a node certificate is valid (rotate before: `docs/deploy.md`).
pub const NODE_VALID_DAYS: i64 = 825;
/// Days the fleet CA is valid.
pub const CA_VALID_DAYS: i64 = 3650;
/// The router's default port (Zenoh's).
pub const DEFAULT_PORT: u16 = 7447;

/// The secure link the configs use; both are TLS 1.3 with client certificates.
///
/// QUIC is the default: Zenoh 1.10's `tls` link reads and writes one rustls connection from
/// two tasks at once, which rustls does not support (eclipse-zenoh/zenoh#2557); under steady
/// traffic its links fail with "handshake not complete" every few tens of seconds and every
/// token on them flaps (seen in `tests/security.rs`' network namespaces). QUIC (quinn) has
/// separate send and receive streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Protocol {
    /// `quic/HOST:PORT`, UDP.
    #[default]
    Quic,
    /// `tls/HOST:PORT`, TCP.
    Tls,
}

impl Protocol {
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Quic => "quic",
            Protocol::Tls => "tls",
        }
    }
}

/// What can go wrong making certificates.
#[derive(Debug, thiserror::Error)]
pub enum CertError {
    #[error("node id `{id}`: {problem}")]
    BadNode { id: String, problem: String },
    #[error("fleet id `{id}`: {problem}")]
    BadFleet { id: String, problem: String },
    #[error("the CA key: {0}")]
    CaKey(String),
    #[error("certificate generation: {0}")]
    Rcgen(#[from] rcgen::Error),
}

/// What a node may do, from its id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Shore,
    Tank,
    /// Subscribes to the whole fleet, sends nothing.
    Recorder,
    Vehicle,
}

impl Role {
    pub fn of(node: &str) -> Role {
        match node {
            "shore" => Role::Shore,
            "tank" => Role::Tank,
            n if n == "recorder" || n.starts_with("recorder-") => Role::Recorder,
            _ => Role::Vehicle,
        }
    }
}

/// Checks a node id: a valid vehicle id, or one of the fixed roles.
pub fn check_node(id: &str) -> Result<Role, CertError> {
    let role = Role::of(id);
    if role == Role::Vehicle {
        VehicleId::new(id).map_err(|e| CertError::BadNode {
            id: id.to_owned(),
            problem: e.to_string(),
        })?;
    } else if id.is_empty() || id.contains(shoal_msgs::id::FORBIDDEN_ID_CHARS) {
        return Err(CertError::BadNode {
            id: id.to_owned(),
            problem: "not a valid id".into(),
        });
    }
    Ok(role)
}

/// Checks a fleet id.
pub fn check_fleet(id: &str) -> Result<FleetId, CertError> {
    FleetId::new(id).map_err(|e| CertError::BadFleet {
        id: id.to_owned(),
        problem: e.to_string(),
    })
}

/// A certificate and its private key, PEM.
#[derive(Debug, Clone)]
pub struct Issued {
    pub cert_pem: String,
    pub key_pem: String,
}

/// The fleet CA: its certificate and the key that signs every node's.
pub struct FleetCa {
    fleet: FleetId,
    issuer: Issuer<'static, KeyPair>,
    pub cert_pem: String,
    pub key_pem: String,
}

fn ca_params(fleet: &FleetId, now: time::OffsetDateTime) -> CertificateParams {
    let mut p = CertificateParams::default();
    let mut dn = DistinguishedName::new();
    dn.push(DnType::CommonName, format!("shoal fleet {fleet} CA"));
    dn.push(DnType::OrganizationName, "shoal");
    p.distinguished_name = dn;
    p.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    p.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::CrlSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    p.not_before = now - time::Duration::days(1);
    p.not_after = now + time::Duration::days(CA_VALID_DAYS);
    p
}

fn now() -> time::OffsetDateTime {
    time::OffsetDateTime::now_utc()
}

impl FleetCa {
    /// A new CA for `fleet`.
    pub fn generate(fleet: &FleetId) -> Result<Self, CertError> {
        let key = KeyPair::generate()?;
        let params = ca_params(fleet, now());
        let cert = params.self_signed(&key)?;
        let key_pem = key.serialize_pem();
        Ok(Self {
            fleet: fleet.clone(),
            cert_pem: cert.pem(),
            key_pem,
            issuer: Issuer::new(params, key),
        })
    }

    /// The CA of `fleet` from its certificate and key (`shoal certs add`). The issuer name is
    /// rebuilt from the fleet id exactly as [`FleetCa::generate`] made it; the key must be the
    /// one of `cert_pem` (checked).
    pub fn load(fleet: &FleetId, cert_pem: &str, key_pem: &str) -> Result<Self, CertError> {
        let key = KeyPair::from_pem(key_pem).map_err(|e| CertError::CaKey(e.to_string()))?;
        let params = ca_params(fleet, now());
        // The CA certificate must hold this key's public key.
        let der = pem::parse(cert_pem)
            .map_err(|e| CertError::CaKey(format!("the CA certificate is not PEM: {e}")))?;
        if !contains(der.contents(), key.public_key_raw()) {
            return Err(CertError::CaKey(
                "the key does not belong to the CA certificate".into(),
            ));
        }
        Ok(Self {
            fleet: fleet.clone(),
            cert_pem: cert_pem.to_owned(),
            key_pem: key_pem.to_owned(),
            issuer: Issuer::new(params, key),
        })
    }

    pub fn fleet(&self) -> &FleetId {
        &self.fleet
    }

    /// A client certificate for `node` (CN = the node id; also its DNS name).
    pub fn issue_node(&self, node: &str) -> Result<Issued, CertError> {
        check_node(node)?;
        self.issue(node, &[node.to_owned()], false)
    }

    /// The router's certificate: CN `router`, valid for every name or address in `hosts`
    /// (what clients connect to and check).
    pub fn issue_router(&self, hosts: &[String]) -> Result<Issued, CertError> {
        self.issue("router", hosts, true)
    }

    fn issue(&self, cn: &str, names: &[String], server: bool) -> Result<Issued, CertError> {
        let key = KeyPair::generate()?;
        let mut p = CertificateParams::default();
        let mut dn = DistinguishedName::new();
        dn.push(DnType::CommonName, cn);
        dn.push(
            DnType::OrganizationName,
            format!("shoal fleet {}", self.fleet),
        );
        p.distinguished_name = dn;
        p.subject_alt_names = names
            .iter()
            .map(|n| match n.parse::<std::net::IpAddr>() {
                Ok(ip) => Ok(SanType::IpAddress(ip)),
                Err(_) => n.clone().try_into().map(SanType::DnsName),
            })
            .collect::<Result<_, _>>()?;
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = if server {
            vec![
                ExtendedKeyUsagePurpose::ServerAuth,
                ExtendedKeyUsagePurpose::ClientAuth,
            ]
        } else {
            vec![ExtendedKeyUsagePurpose::ClientAuth]
        };
        p.use_authority_key_identifier_extension = true;
        let t = now();
        p.not_before = t - time::Duration::days(1);
        p.not_after = t + time::Duration::days(NODE_VALID_DAYS);
        let cert = p.signed_by(&key, &self.issuer)?;
        Ok(Issued {
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
        })
    }
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    !needle.is_empty() && haystack.windows(needle.len()).any(|w| w == needle)
}

/// Where a node finds its files once installed: `<dir>/ca.pem`, `<dir>/cert.pem`,
/// `<dir>/key.pem`.
#[derive(Debug, Clone)]
pub struct Paths {
    pub ca: String,
    pub cert: String,
    pub key: String,
}

impl Paths {
    pub fn in_dir(dir: &str) -> Self {
        let d = dir.trim_end_matches('/');
        Self {
            ca: format!("{d}/ca.pem"),
            cert: format!("{d}/cert.pem"),
            key: format!("{d}/key.pem"),
        }
    }
}

fn json(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| format!("\"{s}\""))
}

fn list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| json(s)).collect();
    format!("[{}]", quoted.join(", "))
}

/// A node's Zenoh client config: mTLS to `connect` (e.g. `quic/shore.lab:7447`), listening
/// nowhere, retrying the router for ever (a restarted router is rejoined), no scouting.
pub fn client_config(node: &str, fleet: &FleetId, connect: &str, paths: &Paths) -> String {
    let protocol = json(connect.split('/').next().unwrap_or("quic"));
    format!(
        r#"// Zenoh client config of node `{node}` in fleet `{fleet}`, made by `shoal certs`.
// mTLS to the fleet router; its certificate's CN `{node}` is what the router's access control
// knows it by (docs/deploy.md).
{{
  mode: "client",
  connect: {{
    endpoints: [{connect}],
    // Keep trying: a restarted router is rejoined (docs/deploy.md, "Faults").
    timeout_ms: -1,
    exit_on_failure: false,
  }},
  listen: {{ endpoints: [] }},
  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
  adminspace: {{ enabled: false }},
  transport: {{
    link: {{
      protocols: [{protocol}],
      tls: {{
        root_ca_certificate: {ca},
        connect_certificate: {cert},
        connect_private_key: {key},
        enable_mtls: true,
        verify_name_on_connect: true,
        close_link_on_expiration: true,
      }},
      // A frozen router or node is noticed after the lease (a crashed one at once).
      tx: {{ lease: 3000, keep_alive: 4 }},
    }},
  }},
}}
"#,
        connect = json(connect),
        ca = json(&paths.ca),
        cert = json(&paths.cert),
        key = json(&paths.key),
    )
}

/// One access-control rule.
#[derive(Clone)]
struct Rule {
    id: String,
    flows: &'static [&'static str],
    messages: &'static [&'static str],
    keys: Vec<String>,
}

/// The rules of one node, by role (`docs/protocol.md` §6 has them as a table).
fn rules_of(node: &str, fleet: &FleetId) -> Vec<Rule> {
    let f = format!("shoal/{fleet}");
    let all = format!("{f}/**");
    let rule = |id: &str, flows, messages, keys: Vec<String>| Rule {
        id: format!("{node}-{id}"),
        flows,
        messages,
        keys,
    };
    // Everyone may learn of subscribers and queryables (declarations, no data).
    let declarations = rule(
        "learns-declarations",
        &["egress"],
        &["declare_subscriber", "declare_queryable"],
        vec![all.clone()],
    );
    // The shore and a recorder hear the whole fleet.
    let watcher = vec![
        rule(
            "watches",
            &["ingress"],
            &[
                "declare_subscriber",
                "declare_liveliness_subscriber",
                "liveliness_query",
            ],
            vec![all.clone()],
        ),
        rule(
            "hears",
            &["egress"],
            &["put", "liveliness_token", "reply"],
            vec![all.clone()],
        ),
        declarations.clone(),
    ];
    match Role::of(node) {
        Role::Shore => vec![
            rule(
                "commands",
                &["ingress"],
                &["put", "query"],
                vec![format!("{f}/*/cmd"), format!("{f}/*/path")],
            ),
            rule(
                "hears-answers",
                &["egress"],
                &["reply"],
                vec![format!("{f}/*/cmd"), format!("{f}/*/path")],
            ),
            rule(
                "announces",
                &["ingress"],
                &["put", "liveliness_token"],
                vec![format!("{f}/shore/heartbeat"), format!("{f}/shore/alive")],
            ),
        ]
        .into_iter()
        .chain(watcher)
        .collect(),
        Role::Recorder => watcher,
        Role::Tank => vec![
            rule(
                "publishes",
                &["ingress"],
                &["put"],
                vec![format!("{f}/tank/*/sensors"), format!("{f}/clock")],
            ),
            rule(
                "subscribes",
                &["ingress"],
                &[
                    "declare_subscriber",
                    "declare_liveliness_subscriber",
                    "liveliness_query",
                ],
                vec![
                    format!("{f}/tank/*/thrust"),
                    format!("{f}/*/alive"),
                    format!("{f}/shore/heartbeat"),
                ],
            ),
            rule(
                "hears",
                &["egress"],
                &["put", "liveliness_token", "reply"],
                vec![
                    format!("{f}/tank/*/thrust"),
                    format!("{f}/*/alive"),
                    format!("{f}/shore/heartbeat"),
                ],
            ),
            declarations,
        ],
        Role::Vehicle => {
            let v = format!("{f}/{node}");
            let own_queries = vec![format!("{v}/path"), format!("{v}/cmd")];
            vec![
                rule(
                    "publishes",
                    &["ingress"],
                    &["put"],
                    vec![
                        format!("{v}/state"),
                        format!("{v}/telemetry"),
                        format!("{v}/failsafe"),
                        format!("{f}/tank/{node}/thrust"),
                    ],
                ),
                rule(
                    "is-alive",
                    &["ingress"],
                    &["liveliness_token"],
                    vec![format!("{v}/alive")],
                ),
                rule(
                    "answers",
                    &["ingress"],
                    &["declare_queryable", "reply"],
                    own_queries.clone(),
                ),
                rule("is-asked", &["egress"], &["query"], own_queries),
                rule(
                    "subscribes",
                    &["ingress"],
                    &["declare_subscriber"],
                    vec![
                        format!("{v}/cmd"),
                        format!("{f}/tank/{node}/sensors"),
                        format!("{f}/shore/heartbeat"),
                        format!("{f}/clock"),
                    ],
                ),
                rule(
                    "hears",
                    &["egress"],
                    &["put"],
                    vec![
                        format!("{v}/cmd"),
                        format!("{f}/tank/{node}/sensors"),
                        format!("{f}/shore/heartbeat"),
                        format!("{f}/clock"),
                    ],
                ),
                rule(
                    "watches-shore",
                    &["ingress"],
                    &["declare_liveliness_subscriber", "liveliness_query"],
                    vec![format!("{f}/shore/alive")],
                ),
                rule(
                    "hears-shore",
                    &["egress"],
                    &["liveliness_token", "reply"],
                    vec![format!("{f}/shore/alive")],
                ),
                declarations,
            ]
        }
    }
}

/// The router's config: listens on `listen` (e.g. `quic/0.0.0.0:7447`) with mTLS only, and an
/// access-control policy, default deny, one subject per node of `nodes` (by certificate CN).
pub fn router_config(fleet: &FleetId, listen: &str, nodes: &[String], paths: &Paths) -> String {
    let protocol = json(listen.split('/').next().unwrap_or("quic"));
    let mut rules = String::new();
    let mut subjects = String::new();
    let mut policies = String::new();
    for node in nodes {
        let rs = rules_of(node, fleet);
        let _ = writeln!(rules, "      // {node} ({:?})", Role::of(node));
        for r in &rs {
            let flows: Vec<String> = r.flows.iter().map(|s| s.to_string()).collect();
            let messages: Vec<String> = r.messages.iter().map(|s| s.to_string()).collect();
            let _ = writeln!(
                rules,
                "      {{ id: {}, permission: \"allow\", flows: {}, messages: {},\n        key_exprs: {} }},",
                json(&r.id),
                list(&flows),
                list(&messages),
                list(&r.keys)
            );
        }
        let _ = writeln!(
            subjects,
            "      {{ id: {}, cert_common_names: [{}] }},",
            json(&format!("subject-{node}")),
            json(node)
        );
        let ids: Vec<String> = rs.iter().map(|r| r.id.clone()).collect();
        let _ = writeln!(
            policies,
            "      {{ id: {}, rules: {}, subjects: [{}] }},",
            json(&format!("policy-{node}")),
            list(&ids),
            json(&format!("subject-{node}"))
        );
    }
    format!(
        r#"// The router of fleet `{fleet}`, made by `shoal certs`: TLS 1.3 with client certificates
// (mTLS) only, and access control — default deny, one subject per node, recognised by the CN
// of the certificate it connects with (docs/deploy.md; the rules are docs/protocol.md §6).
//   shoal router --config router.json5      (or: zenohd -c router.json5)
// Add a vehicle with `shoal certs add --node ID`: it rewrites this file.
{{
  mode: "router",
  listen: {{ endpoints: [{listen}] }},
  connect: {{ endpoints: [] }},
  scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }},
  adminspace: {{ enabled: false }},
  transport: {{
    link: {{
      protocols: [{protocol}],
      tls: {{
        root_ca_certificate: {ca},
        listen_certificate: {cert},
        listen_private_key: {key},
        enable_mtls: true,
        close_link_on_expiration: true,
      }},
      tx: {{ lease: 3000, keep_alive: 4 }},
    }},
  }},
  access_control: {{
    enabled: true,
    default_permission: "deny",
    rules: [
{rules}    ],
    subjects: [
{subjects}    ],
    policies: [
{policies}    ],
  }},
}}
"#,
        listen = json(listen),
        ca = json(&paths.ca),
        cert = json(&paths.cert),
        key = json(&paths.key),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fleet() -> FleetId {
        FleetId::new("lab").unwrap()
    }

    #[test]
    fn roles_follow_the_node_id() {
        assert_eq!(Role::of("shore"), Role::Shore);
        assert_eq!(Role::of("tank"), Role::Tank);
        assert_eq!(Role::of("recorder-2"), Role::Recorder);
        assert_eq!(Role::of("auv1"), Role::Vehicle);
        assert!(check_node("a/b").is_err());
        assert!(check_node("*").is_err());
    }

    #[test]
    fn a_loaded_ca_signs_like_the_generated_one_and_refuses_a_foreign_key() {
        let ca = FleetCa::generate(&fleet()).unwrap();
        let again = FleetCa::load(&fleet(), &ca.cert_pem, &ca.key_pem).unwrap();
        let node = again.issue_node("auv3").unwrap();
        assert!(node.cert_pem.starts_with("-----BEGIN CERTIFICATE-----"));
        let other = FleetCa::generate(&fleet()).unwrap();
        let err = FleetCa::load(&fleet(), &ca.cert_pem, &other.key_pem)
            .err()
            .expect("a foreign key is refused");
        assert!(err.to_string().contains("does not belong"), "{err}");
    }

    #[test]
    fn generated_configs_are_valid_zenoh_configs() {
        let nodes: Vec<String> = ["shore", "tank", "recorder", "auv1", "auv2"]
            .map(String::from)
            .to_vec();
        let p = Paths::in_dir("/etc/shoal/tls");
        let router = router_config(&fleet(), "quic/0.0.0.0:7447", &nodes, &p);
        let c = zenoh::Config::from_json5(&router).unwrap_or_else(|e| panic!("{e}\n{router}"));
        assert_eq!(
            c.get_json("access_control/default_permission").unwrap(),
            "\"deny\""
        );
        for n in &nodes {
            let client = client_config(n, &fleet(), "quic/shore.lab:7447", &p);
            zenoh::Config::from_json5(&client).unwrap_or_else(|e| panic!("{e}\n{client}"));
        }
    }

    #[test]
    fn a_vehicle_rule_never_names_another_vehicle_or_a_wildcard_it_could_write() {
        let rs = rules_of("auv2", &fleet());
        for r in rs.iter().filter(|r| r.flows.contains(&"ingress")) {
            for k in &r.keys {
                let own = k.contains("/auv2/") || k.ends_with("/auv2");
                let listens = r.messages.iter().all(|m| {
                    m.starts_with("declare_") || *m == "liveliness_query" || *m == "reply"
                });
                assert!(own || listens, "rule {} lets auv2 send on {k}", r.id);
                if r.messages.contains(&"put") || r.messages.contains(&"reply") {
                    assert!(!k.contains('*'), "rule {} writes a wildcard {k}", r.id);
                }
            }
        }
    }
}
