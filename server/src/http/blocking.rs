//! Physics and the database run on tokio's blocking threads, never on its async workers.

use super::error::ApiError;
use axum::http::StatusCode;

/// Runs `f` off the async workers: `block_in_place` hands this worker's queue to another thread
/// and runs `f` here, without the hand-off and wake-up that `spawn_blocking` costs. A panic in `f`
/// is a 500 with a JSON body, not a lost connection.
pub async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::block_in_place(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))).unwrap_or_else(|_| {
        Err(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "the simulation failed",
        ))
    })
}
