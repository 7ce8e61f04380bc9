//! The node's private parameters on the master's parameter server (`~scan_topic` and the like,
//! as `rosparam set /rinav/scan_topic /base_scan` or a launch file's `<param>` sets them),
//! read once at start with the master's XML-RPC `getParam` (ROS Master API,
//! <http://wiki.ros.org/ROS/Master_API>: `getParam(caller_id, key) -> (code, status, value)`,
//! code 1 on success, -1 when the key is not set).

use serde_xmlrpc::Value;

/// A parameter that is set but cannot be used.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ParamError {
    /// The master did not answer or answered something that is not XML-RPC.
    Master(String),
    /// The parameter has another type than the one asked for.
    Type {
        /// Its full name.
        key: String,
        /// What was expected.
        expected: &'static str,
        /// What it holds.
        found: String,
    },
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamError::Master(e) => write!(f, "the parameter server: {e}"),
            ParamError::Type { key, expected, found } => write!(f, "{key} must be {expected}, it is {found}"),
        }
    }
}

impl std::error::Error for ParamError {}

/// The private parameters of node `name` on the master at `master_uri`.
pub struct Params {
    client: reqwest::Client,
    master_uri: String,
    name: String,
}

impl Params {
    /// The parameters of node `name` (without a leading slash).
    pub fn of(master_uri: &str, name: &str) -> Self {
        Params {
            client: reqwest::Client::new(),
            master_uri: master_uri.to_string(),
            name: format!("/{}", name.trim_start_matches('/')),
        }
    }

    async fn get(&self, key: &str) -> Result<(String, Option<Value>), ParamError> {
        let full = format!("{}/{key}", self.name);
        let master = |e: &dyn std::fmt::Display| ParamError::Master(e.to_string());
        let request =
            serde_xmlrpc::request_to_string("getParam", vec![self.name.clone().into(), full.clone().into()])
                .map_err(|e| master(&e))?;
        let response =
            self.client.post(&self.master_uri).body(request).send().await.map_err(|e| master(&e))?;
        let text = response.text().await.map_err(|e| master(&e))?;
        let (code, _status, value) =
            serde_xmlrpc::response_from_str::<(i32, String, Value)>(&text).map_err(|e| master(&e))?;
        Ok((full, (code == 1).then_some(value)))
    }

    /// `~key` as a string, when it is set.
    pub async fn string(&self, key: &str) -> Result<Option<String>, ParamError> {
        match self.get(key).await? {
            (_, None) => Ok(None),
            (_, Some(Value::String(s))) => Ok(Some(s)),
            (key, Some(other)) => {
                Err(ParamError::Type { key, expected: "a string", found: format!("{other:?}") })
            }
        }
    }

    /// `~key` as a boolean, when it is set.
    pub async fn boolean(&self, key: &str) -> Result<Option<bool>, ParamError> {
        match self.get(key).await? {
            (_, None) => Ok(None),
            (_, Some(Value::Bool(b))) => Ok(Some(b)),
            (key, Some(other)) => {
                Err(ParamError::Type { key, expected: "true or false", found: format!("{other:?}") })
            }
        }
    }
}
