//! Every failure is JSON `{code, message, field?, expected?, got?}` with its HTTP status: never
//! HTML, never a 500 for bad input.

use axum::Json;
use axum::extract::rejection::JsonRejection;
use axum::extract::{FromRequest, FromRequestParts, Path, Query, Request};
use axum::http::request::Parts;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde::de::{DeserializeOwned, IgnoredAny};
use utoipa::ToSchema;

/// The body of every error response.
#[derive(Clone, Debug, PartialEq, Serialize, ToSchema)]
pub struct ApiError {
    #[serde(skip)]
    pub status: StatusCode,
    /// A stable machine-readable code, e.g. `unknown_env`, `bad_action`, `session_expired`.
    pub code: &'static str,
    pub message: String,
    /// The request field at fault.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub expected: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub got: Option<String>,
    /// Seconds to wait before retrying (429).
    #[serde(skip)]
    pub retry_after: Option<u64>,
}

impl ApiError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            code,
            message: message.into(),
            field: None,
            expected: None,
            got: None,
            retry_after: None,
        }
    }

    pub fn field(mut self, field: &str) -> Self {
        self.field = Some(field.to_string());
        self
    }

    pub fn expected(mut self, expected: impl Into<String>, got: impl Into<String>) -> Self {
        self.expected = Some(expected.into());
        self.got = Some(got.into());
        self
    }

    pub fn not_found(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, code, message)
    }

    /// A request whose values fit the schema's types but are refused: out of a bound the schema
    /// states, or by the env (a start out of view, an action of another length than the env's).
    pub fn unprocessable(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, code, message)
    }

    /// A request that does not fit the schema's types: 400, so that a 422 always means a refused
    /// value.
    pub fn bad_request(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, code, message)
    }

    /// A failure of the leaderboard database: logged, and a 503 the client may retry.
    pub fn store_unavailable(e: rusqlite::Error) -> Self {
        tracing::error!(error = %e, "leaderboard store");
        Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "store_unavailable",
            "the leaderboard database failed; retry",
        )
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut r = (self.status, Json(&self)).into_response();
        if let Some(s) = self.retry_after {
            r.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        if self.status == StatusCode::UNAUTHORIZED {
            r.headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        r
    }
}

/// Maps env errors to statuses: call order 409, input the env refuses 422.
impl From<servoarena_env::episode::EnvError> for ApiError {
    fn from(e: servoarena_env::episode::EnvError) -> Self {
        use servoarena_env::episode::EnvError as E;
        let m = e.to_string();
        match e {
            E::NotReset => Self::new(StatusCode::CONFLICT, "not_reset", m),
            E::EpisodeOver => Self::new(StatusCode::CONFLICT, "episode_over", m),
            E::BadAction(_) => Self::unprocessable("bad_action", m).field("action"),
            E::BadOptions(_) => Self::unprocessable("bad_options", m).field("options"),
            E::NoInitialPose(_) => Self::unprocessable("no_initial_pose", m),
            E::Spec(_) => Self::unprocessable("bad_spec", m).field("config"),
        }
    }
}

/// The largest request body by default (`--body-limit`).
pub const BODY_LIMIT: usize = 64 * 1024;

/// The largest body the routes under it take (a request extension the router sets: the batch
/// routes' is larger).
#[derive(Clone, Copy, Debug)]
pub struct BodyLimit(pub usize);

/// `axum::Json` whose rejections are `ApiError`s: malformed JSON or a body that does not fit the
/// schema 400, a missing or wrong content type 415 (and a charset other than UTF-8), a body
/// over the limit 413 (at once when its Content-Length says so), a body that does not arrive in
/// time 408.
pub struct JsonBody<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for JsonBody<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, _: &S) -> Result<Self, Self::Rejection> {
        json_content_type(req.headers())?;
        let limit = req.extensions().get::<BodyLimit>().map_or(BODY_LIMIT, |l| l.0);
        let too_large = || {
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "body_too_large",
                format!("the request body is over this route's limit of {limit} bytes"),
            )
        };
        let declared = req
            .headers()
            .get(header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok()?.parse::<u64>().ok());
        if declared.is_some_and(|n| n > limit as u64) {
            return Err(too_large());
        }
        let bytes = match axum::body::to_bytes(req.into_body(), limit).await {
            Ok(b) => b,
            Err(e) if caused_by::<http_body_util::LengthLimitError>(&e) => return Err(too_large()),
            Err(e) if caused_by::<tower_http::timeout::TimeoutError>(&e) => {
                return Err(ApiError::new(
                    StatusCode::REQUEST_TIMEOUT,
                    "body_timeout",
                    "the request body did not arrive within the server's request timeout",
                ));
            }
            Err(e) => return Err(ApiError::bad_request("bad_body", e.to_string())),
        };
        // serde reads a struct from a JSON array too (field by field): every body is an object.
        let first = bytes.iter().find(|b| !b.is_ascii_whitespace());
        if first != Some(&b'{') && serde_json::from_slice::<IgnoredAny>(&bytes).is_ok() {
            return Err(ApiError::bad_request(
                "invalid_body",
                "the request body must be a JSON object",
            ));
        }
        match Json::<T>::from_bytes(&bytes) {
            Ok(Json(v)) => Ok(Self(v)),
            // serde_json calls some type errors syntax errors (null for an enum: "expected
            // value"): JSON that parses is a body that does not fit the schema.
            Err(JsonRejection::JsonSyntaxError(e)) if serde_json::from_slice::<IgnoredAny>(&bytes).is_ok() => {
                Err(ApiError::bad_request("invalid_body", e.body_text()))
            }
            Err(rejection) => Err(rejection_error(rejection)),
        }
    }
}

/// Whether reading the body failed for a cause of type `E`: the connection's deadline for it
/// (`connections::serve` puts one on every request body), or the size limit.
fn caused_by<E: std::error::Error + 'static>(error: &axum::Error) -> bool {
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(error);
    while let Some(e) = cause {
        if e.is::<E>() {
            return true;
        }
        cause = e.source();
    }
    false
}

/// `application/json` or `application/*+json`, as axum's `Json` takes it, in UTF-8: a charset
/// parameter, if any, must say so (the body is read as UTF-8 whatever it says).
fn json_content_type(headers: &HeaderMap) -> Result<(), ApiError> {
    let Some(v) = headers.get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()) else {
        return Err(unsupported_media_type());
    };
    let mut parts = v.split(';');
    let essence = parts.next().unwrap_or("").trim().to_ascii_lowercase();
    let json = match essence.split_once('/') {
        Some(("application", sub)) => sub == "json" || sub.ends_with("+json"),
        _ => false,
    };
    if !json {
        return Err(unsupported_media_type());
    }
    for param in parts {
        let (name, value) = param.split_once('=').unwrap_or((param, ""));
        let value = value.trim().trim_matches('"');
        if name.trim().eq_ignore_ascii_case("charset")
            && !(value.eq_ignore_ascii_case("utf-8") || value.eq_ignore_ascii_case("utf8"))
        {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "unsupported_charset",
                "the body must be UTF-8: send charset=utf-8 or no charset",
            )
            .expected("utf-8", value));
        }
    }
    Ok(())
}

fn unsupported_media_type() -> ApiError {
    ApiError::new(
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "unsupported_media_type",
        "send the body as application/json",
    )
}

/// `axum::extract::Path` whose rejection (e.g. an id that is not UTF-8 once decoded) is a JSON
/// 404, as an unknown id is, rather than axum's plain text.
pub struct PathParam<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned + Send> FromRequestParts<S> for PathParam<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        match Path::<T>::from_request_parts(parts, state).await {
            Ok(Path(v)) => Ok(Self(v)),
            Err(r) => Err(ApiError::not_found("bad_path", r.body_text())),
        }
    }
}

/// `axum::extract::Query` whose rejection (a repeated or ill-typed parameter) is a JSON 400.
pub struct QueryParams<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequestParts<S> for QueryParams<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        match Query::<T>::from_request_parts(parts, state).await {
            Ok(Query(v)) => Ok(Self(v)),
            Err(r) => Err(ApiError::bad_request("invalid_query", r.body_text())),
        }
    }
}

fn rejection_error(r: JsonRejection) -> ApiError {
    let text = r.body_text();
    match r {
        JsonRejection::JsonDataError(_) => ApiError::bad_request("invalid_body", text),
        JsonRejection::JsonSyntaxError(_) => ApiError::bad_request("malformed_json", text),
        JsonRejection::MissingJsonContentType(_) => unsupported_media_type(),
        JsonRejection::BytesRejection(b) if b.status() == StatusCode::PAYLOAD_TOO_LARGE => {
            ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, "body_too_large", text)
        }
        _ => ApiError::bad_request("bad_body", text),
    }
}
