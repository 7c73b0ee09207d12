//! The one error of the command layer: a refusal or failure said in words, a library error
//! passed on as it is, or either with what the command was doing when it happened.

/// A command's result: its exit status, or why it could not run.
pub type Result<T> = std::result::Result<T, CommandError>;

/// Returns a refusal said in words (anyhow's `bail!`, typed).
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::cli::error::CommandError::Message(format!($($arg)*)))
    };
}
pub(crate) use bail;

/// What a command of [`crate::cli`] failed on. Library errors keep their own type (and name
/// their file); [`CommandError::Context`] says what the command was doing.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// A request the command refuses, or a failure said in words (what to do is in the text).
    #[error("{0}")]
    Message(String),
    /// `source` happened while doing `what` (`writing out/city.db`).
    #[error("{what}")]
    Context {
        /// What the command was doing.
        what: String,
        /// What went wrong.
        #[source]
        source: Box<CommandError>,
    },
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Writing or parsing JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// An output file refused or not written.
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// The data set (patterns, templates).
    #[error(transparent)]
    Data(#[from] crate::template::LoadError),
    /// A patch library.
    #[error(transparent)]
    Library(#[from] crate::library::LibraryError),
    /// A bake.
    #[error(transparent)]
    Bake(#[from] crate::library::BakeError),
    /// A merge of shards.
    #[error(transparent)]
    Merge(#[from] crate::library::MergeError),
    /// The export schema.
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    /// A world (street, stretch, headless run).
    #[error(transparent)]
    World(#[from] crate::world::WorldError),
    /// A map or its partition.
    #[error(transparent)]
    City(#[from] crate::world::city::CityError),
    /// A city file.
    #[error(transparent)]
    CityFile(#[from] crate::world::CityFileError),
    /// A city store.
    #[error(transparent)]
    CityStore(#[from] crate::world::CityStoreError),
    /// A trajectory file.
    #[error(transparent)]
    Recording(#[from] crate::world::RecordingError),
    /// A glTF export of a world.
    #[error(transparent)]
    Gltf(#[from] crate::world::GltfError),
    /// A glTF export of skinned humans.
    #[error(transparent)]
    CrowdGltf(#[from] crate::crowd::CrowdGltfError),
    /// A glTF export of one human template.
    #[error(transparent)]
    TemplateGlb(#[from] crate::crowd::assets::TemplateGlbError),
    /// A character import.
    #[error(transparent)]
    Import(#[from] crate::crowd::assets::ImportError),
    /// The asset database.
    #[error(transparent)]
    AssetDb(#[from] crate::crowd::assets::AssetDbError),
    /// A RON data file (rig mapping, …).
    #[error(transparent)]
    Ron(#[from] crate::ron_file::RonFileError),
    /// The GPU.
    #[cfg(feature = "render")]
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// A scene file.
    #[cfg(feature = "render")]
    #[error(transparent)]
    Scene(#[from] crate::render::SceneError),
    /// Encoding an image.
    #[error(transparent)]
    Image(#[from] image::ImageError),
    /// The window.
    #[cfg(feature = "window")]
    #[error(transparent)]
    Viewer(#[from] crate::app::ViewerError),
    /// A plot.
    #[error(transparent)]
    Plot(#[from] crate::report::PlotError),
    /// An effects file.
    #[cfg(feature = "render")]
    #[error(transparent)]
    Effects(#[from] crate::render::EffectsError),
    /// A window's scene.
    #[cfg(feature = "window")]
    #[error(transparent)]
    WindowScene(#[from] crate::app::SceneBuildError),
    /// A fly-through script.
    #[cfg(feature = "window")]
    #[error(transparent)]
    Script(#[from] crate::app::ScriptError),
}

/// `with_context` and `context` on any result whose error a command can pass on, as anyhow
/// has them: the error kept as the source, what the command was doing as its text.
pub trait Context<T> {
    /// The error with `what()` said before it.
    ///
    /// # Errors
    /// The error of `self`, with its context.
    fn with_context<F: FnOnce() -> String>(self, what: F) -> std::result::Result<T, CommandError>;
    /// The error with `what` said before it.
    ///
    /// # Errors
    /// The error of `self`, with its context.
    fn context(self, what: &str) -> std::result::Result<T, CommandError>;
}

impl<T, E: Into<CommandError>> Context<T> for std::result::Result<T, E> {
    fn with_context<F: FnOnce() -> String>(self, what: F) -> std::result::Result<T, CommandError> {
        self.map_err(|e| CommandError::Context { what: what(), source: Box::new(e.into()) })
    }

    fn context(self, what: &str) -> std::result::Result<T, CommandError> {
        self.with_context(|| what.to_owned())
    }
}

impl From<String> for CommandError {
    fn from(text: String) -> Self {
        Self::Message(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_context_says_what_and_keeps_the_cause_as_source() {
        let e: Result<()> = Err(std::io::Error::other("disk full")).context("writing out/a.db");
        let e = e.unwrap_err();
        assert_eq!(e.to_string(), "writing out/a.db");
        let cause = std::error::Error::source(&e).map(ToString::to_string);
        assert_eq!(cause.as_deref(), Some("disk full"));
    }
}
