//! `servoarena token create|list|revoke`: the bearer tokens that start scored evaluations.

use crate::db::Db;
use std::path::Path;

pub fn create(db: &Path, name: &str) -> Result<(), Box<dyn std::error::Error>> {
    let db = Db::open(db)?;
    let (id, token) = db
        .create_token(name)
        .map_err(|e| format!("cannot create token {name:?} (names are unique): {e}"))?;
    // The token is shown once; the database keeps only its digest.
    println!("{}", serde_json::json!({ "id": id, "name": name, "token": token }));
    Ok(())
}

pub fn list(db: &Path) -> Result<(), Box<dyn std::error::Error>> {
    for t in Db::open(db)?.tokens()? {
        println!("{}", serde_json::to_string(&t)?);
    }
    Ok(())
}

pub fn revoke(db: &Path, name_or_id: &str) -> Result<(), Box<dyn std::error::Error>> {
    if !Db::open(db)?.revoke_token(name_or_id)? {
        return Err(format!("no active token {name_or_id:?}").into());
    }
    println!("{}", serde_json::json!({ "revoked": name_or_id }));
    Ok(())
}
