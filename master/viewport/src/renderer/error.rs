//! What can go wrong creating the viewport's GL objects.

/// What can go wrong creating the viewport's GL objects.
#[derive(Debug, thiserror::Error)]
pub enum ViewportError {
    /// The driver refused to create an object (out of memory, lost context).
    #[error("could not create a GL {what}: {message}")]
    Create {
        /// Which kind of object ("buffer", "vertex array", "shader", "program").
        what: &'static str,
        /// The driver's message.
        message: String,
    },
    /// A shader did not compile (a driver without GLSL 3.30 core / 3.00 es).
    #[error("the {stage} shader of the {program} program did not compile: {log}")]
    ShaderCompile {
        /// Which program ("points", "shaded", "lines").
        program: &'static str,
        /// "vertex" or "fragment".
        stage: &'static str,
        /// The compiler's log.
        log: String,
    },
    /// A program did not link.
    #[error("the {program} program did not link: {log}")]
    ProgramLink {
        /// Which program.
        program: &'static str,
        /// The linker's log.
        log: String,
    },
}

/// A GL object the driver created, or the error naming `what` it refused.
pub(super) fn created<T>(what: &'static str, r: Result<T, String>) -> Result<T, ViewportError> {
    r.map_err(|message| ViewportError::Create { what, message })
}
