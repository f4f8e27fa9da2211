//! Ports declared once, as typed handles.
//!
//! A node type declares its ports in one function, [`crate::Node::declare`], which
//! returns a struct of handles; each port's name, type, default and doc are written there
//! and nowhere else. The node reads and writes by handle (`ctx.get(self.p.speed)?`,
//! `ctx.set(self.p.pose, v)?`): no index appears in plugin code, and a default lives only
//! in the declaration (the host fills it in when the tree leaves the port out).
//!
//! ```ignore
//! #[derive(Clone, Copy)]
//! struct MovePorts { speed: Input<f64>, target: Input<Pose>, reached: Output<bool> }
//!
//! fn declare(d: &mut Declare) -> MovePorts {
//!     MovePorts {
//!         speed: d.input::<f64>("speed").default(0.17).doc("max speed, m/s"),
//!         target: d.input::<Pose>("target").doc("where to go"),
//!         reached: d.output::<bool>("reached").doc("whether it got there"),
//!     }
//! }
//! ```
//!
//! A port set shared by several node types is a struct with its own `declare` function
//! that each node's `declare` calls (see `tines_feeding::servo::ServoPorts`).

use std::marker::PhantomData;

use nalgebra::Isometry3;

use crate::decl::PortDecl;
use crate::value::{TensorView, Type, Value, ValueRef};

/// A rigid transform (position in metres, rotation): the `pose` port type.
pub type Pose = Isometry3<f64>;

/// The tensor port type: reads give a zero-copy [`TensorView`], writes take a `Tensor`
/// (`Tensor::f32(shape, data)?`, `Tensor::u8(..)?`, which check the shape).
pub use tines_value::Tensor;

/// Marker of a list port of any items: reads give the items as [`ValueRef`]s, writes
/// take a [`Value::List`]. Lists of numbers are better declared as `Vec<f64>`.
pub enum List {}

/// Marker of a port of any type: reads give a [`ValueRef`], writes take a [`Value`].
pub enum Any {}

/// A type a port can carry: what reading it gives and what writing (or a default) takes.
pub trait PortType: 'static {
    /// The type declared to the host.
    const TYPE: Type;
    /// What a default or an output takes.
    type Owned;
    /// What reading gives, borrowed for the length of the call.
    type View<'a>;
    /// The value as this type; `None` when it holds another type.
    fn view(v: ValueRef<'_>) -> Option<Self::View<'_>>;
    fn to_value(v: Self::Owned) -> Value;
}

impl PortType for f64 {
    const TYPE: Type = Type::Float;
    type Owned = f64;
    type View<'a> = f64;
    fn view(v: ValueRef<'_>) -> Option<f64> {
        v.as_f64()
    }
    fn to_value(v: f64) -> Value {
        Value::Float(v)
    }
}

impl PortType for i64 {
    const TYPE: Type = Type::Int;
    type Owned = i64;
    type View<'a> = i64;
    fn view(v: ValueRef<'_>) -> Option<i64> {
        match v {
            ValueRef::Int(i) => Some(i),
            _ => None,
        }
    }
    fn to_value(v: i64) -> Value {
        Value::Int(v)
    }
}

impl PortType for bool {
    const TYPE: Type = Type::Bool;
    type Owned = bool;
    type View<'a> = bool;
    fn view(v: ValueRef<'_>) -> Option<bool> {
        match v {
            ValueRef::Bool(b) => Some(b),
            _ => None,
        }
    }
    fn to_value(v: bool) -> Value {
        Value::Bool(v)
    }
}

impl PortType for String {
    const TYPE: Type = Type::String;
    type Owned = String;
    type View<'a> = &'a str;
    fn view(v: ValueRef<'_>) -> Option<&str> {
        match v {
            ValueRef::Str(s) => Some(s),
            _ => None,
        }
    }
    fn to_value(v: String) -> Value {
        Value::from(v)
    }
}

impl PortType for Pose {
    const TYPE: Type = Type::Pose;
    type Owned = Pose;
    type View<'a> = Pose;
    fn view(v: ValueRef<'_>) -> Option<Pose> {
        match v {
            ValueRef::Pose(p) => Some(p),
            _ => None,
        }
    }
    fn to_value(v: Pose) -> Value {
        Value::Pose(v)
    }
}

impl PortType for Tensor {
    const TYPE: Type = Type::Tensor;
    type Owned = Tensor;
    type View<'a> = TensorView<'a>;
    fn view(v: ValueRef<'_>) -> Option<TensorView<'_>> {
        match v {
            ValueRef::Tensor(t) => Some(t),
            _ => None,
        }
    }
    fn to_value(v: Tensor) -> Value {
        Value::from(v)
    }
}

/// A list of numbers (a point, a box): ints read as floats.
impl PortType for Vec<f64> {
    const TYPE: Type = Type::List;
    type Owned = Vec<f64>;
    type View<'a> = Vec<f64>;
    fn view(v: ValueRef<'_>) -> Option<Vec<f64>> {
        match v {
            ValueRef::List(_) => v.list_items()?.iter().map(ValueRef::as_f64).collect(),
            _ => None,
        }
    }
    fn to_value(v: Vec<f64>) -> Value {
        Value::floats(&v)
    }
}

/// A list of lists of numbers (detections, polygons).
impl PortType for Vec<Vec<f64>> {
    const TYPE: Type = Type::List;
    type Owned = Vec<Vec<f64>>;
    type View<'a> = Vec<Vec<f64>>;
    fn view(v: ValueRef<'_>) -> Option<Vec<Vec<f64>>> {
        match v {
            ValueRef::List(_) => v
                .list_items()?
                .into_iter()
                .map(<Vec<f64> as PortType>::view)
                .collect(),
            _ => None,
        }
    }
    fn to_value(v: Vec<Vec<f64>>) -> Value {
        Value::from(v.iter().map(|r| Value::floats(r)).collect::<Vec<_>>())
    }
}

impl PortType for List {
    const TYPE: Type = Type::List;
    type Owned = Value;
    type View<'a> = Vec<ValueRef<'a>>;
    fn view(v: ValueRef<'_>) -> Option<Vec<ValueRef<'_>>> {
        v.list_items()
    }
    fn to_value(v: Value) -> Value {
        v
    }
}

impl PortType for Any {
    const TYPE: Type = Type::Any;
    type Owned = Value;
    type View<'a> = ValueRef<'a>;
    fn view(v: ValueRef<'_>) -> Option<ValueRef<'_>> {
        Some(v)
    }
    fn to_value(v: Value) -> Value {
        v
    }
}

/// What a port handle knows: where the port is and what it is called (for messages).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PortId {
    pub(crate) index: u32,
    pub(crate) name: &'static str,
}

impl PortId {
    pub fn name(&self) -> &'static str {
        self.name
    }
}

macro_rules! handle {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        pub struct $name<T> {
            pub(crate) id: PortId,
            _t: PhantomData<fn() -> T>,
        }

        impl<T> $name<T> {
            pub(crate) fn new(id: PortId) -> Self {
                $name { id, _t: PhantomData }
            }

            /// The port's name, as trees write it.
            pub fn name(&self) -> &'static str {
                self.id.name
            }
        }

        impl<T> Clone for $name<T> {
            fn clone(&self) -> Self {
                *self
            }
        }
        impl<T> Copy for $name<T> {}
        impl<T> std::fmt::Debug for $name<T> {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "{}(`{}`)", stringify!($name), self.id.name)
            }
        }
    };
}

handle!(
    /// An input that always holds a value while the node ticks: it has a default, or the
    /// tree must bind it (the host refuses a tree that leaves it out). Reading it when
    /// its entry is still empty is an error naming the port.
    Input
);
handle!(
    /// An input the tree may leave out: reads give `Option`.
    OptionalInput
);
handle!(
    /// An output.
    Output
);
handle!(
    /// A port read and written (an entry the node updates).
    InOut
);

/// Collects a node type's ports, in the order declared. See the module docs.
#[derive(Default)]
pub struct Declare {
    pub(crate) ports: Vec<PortDecl>,
}

impl Declare {
    fn push<T: PortType>(&mut self, decl: PortDecl) -> PortBuilder<'_, T> {
        let index = self.ports.len() as u32;
        let name = decl.name;
        self.ports.push(decl);
        PortBuilder {
            d: self,
            id: PortId { index, name },
            _t: PhantomData,
        }
    }

    /// An input port. Finish it with `.doc(...)`; before that `.default(v)` gives it a
    /// default and `.optional()` lets trees leave it out.
    pub fn input<T: PortType>(&mut self, name: &'static str) -> PortBuilder<'_, T, Input<T>> {
        self.push::<T>(PortDecl::input(name, T::TYPE, "")).retype()
    }

    /// An output port. Finish it with `.doc(...)`.
    pub fn output<T: PortType>(&mut self, name: &'static str) -> PortBuilder<'_, T, Output<T>> {
        self.push::<T>(PortDecl::output(name, T::TYPE, "")).retype()
    }

    /// A port both read and written. Finish it with `.doc(...)`.
    pub fn inout<T: PortType>(&mut self, name: &'static str) -> PortBuilder<'_, T, InOut<T>> {
        self.push::<T>(PortDecl::inout(name, T::TYPE, "")).retype()
    }

    /// How many ports are declared so far.
    pub fn len(&self) -> usize {
        self.ports.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ports.is_empty()
    }
}

/// One port being declared; `.doc(...)` finishes it and gives its handle `H`.
#[must_use = "finish the port with `.doc(...)`, which gives its handle"]
pub struct PortBuilder<'d, T, H = Input<T>> {
    d: &'d mut Declare,
    id: PortId,
    _t: PhantomData<fn() -> (T, H)>,
}

impl<'d, T: PortType, H> PortBuilder<'d, T, H> {
    fn retype<H2>(self) -> PortBuilder<'d, T, H2> {
        PortBuilder {
            d: self.d,
            id: self.id,
            _t: PhantomData,
        }
    }

    fn decl(&mut self) -> &mut PortDecl {
        &mut self.d.ports[self.id.index as usize]
    }
}

impl<'d, T: PortType> PortBuilder<'d, T, Input<T>> {
    /// The value the port has when the tree leaves it out: the one place it is written.
    pub fn default(mut self, v: impl Into<T::Owned>) -> Self {
        self.decl().default = Some(T::to_value(v.into()));
        self
    }

    /// Trees may leave the port out; reading gives `None` then.
    pub fn optional(mut self) -> PortBuilder<'d, T, OptionalInput<T>> {
        self.decl().optional = true;
        self.retype()
    }
}

impl<'d, T: PortType> PortBuilder<'d, T, InOut<T>> {
    /// The value the port has when the tree leaves it out.
    pub fn default(mut self, v: impl Into<T::Owned>) -> Self {
        self.decl().default = Some(T::to_value(v.into()));
        self
    }
}

/// Handles a builder can finish into.
pub trait FromPortId {
    #[doc(hidden)]
    fn from_id(id: PortId) -> Self;
}

impl<T> FromPortId for Input<T> {
    fn from_id(id: PortId) -> Self {
        Input::new(id)
    }
}
impl<T> FromPortId for OptionalInput<T> {
    fn from_id(id: PortId) -> Self {
        OptionalInput::new(id)
    }
}
impl<T> FromPortId for Output<T> {
    fn from_id(id: PortId) -> Self {
        Output::new(id)
    }
}
impl<T> FromPortId for InOut<T> {
    fn from_id(id: PortId) -> Self {
        InOut::new(id)
    }
}

impl<'d, T: PortType, H: FromPortId> PortBuilder<'d, T, H> {
    /// What the port means, shown by `tines nodes`: finishes the declaration.
    pub fn doc(mut self, doc: &'static str) -> H {
        self.decl().doc = doc;
        H::from_id(self.id)
    }
}

/// Input handles whose literal `Init::literal` reads at creation.
pub trait InputPort: Copy {
    type Value: PortType;
    #[doc(hidden)]
    fn id(&self) -> PortId;
}

impl<T: PortType> InputPort for Input<T> {
    type Value = T;
    fn id(&self) -> PortId {
        self.id
    }
}
impl<T: PortType> InputPort for OptionalInput<T> {
    type Value = T;
    fn id(&self) -> PortId {
        self.id
    }
}
impl<T: PortType> InputPort for InOut<T> {
    type Value = T;
    fn id(&self) -> PortId {
        self.id
    }
}

/// Handles `Ctx::get` reads.
pub trait Readable: Copy {
    /// What a read gives.
    type Out<'a>;
    #[doc(hidden)]
    fn id(&self) -> PortId;
    #[doc(hidden)]
    fn finish<'a>(id: PortId, v: Option<ValueRef<'a>>) -> Result<Self::Out<'a>, crate::NodeError>;
}

fn typed<T: PortType>(id: PortId, v: ValueRef<'_>) -> Result<T::View<'_>, crate::NodeError> {
    let ty = v.type_name();
    T::view(v).ok_or_else(|| {
        crate::NodeError::new(format!(
            "input `{}` holds a {ty}, not a {}",
            id.name,
            T::TYPE.name()
        ))
    })
}

fn empty(id: PortId) -> crate::NodeError {
    crate::NodeError::new(format!(
        "input `{}` holds nothing (its blackboard entry is not set yet)",
        id.name
    ))
}

impl<T: PortType> Readable for Input<T> {
    type Out<'a> = T::View<'a>;
    fn id(&self) -> PortId {
        self.id
    }
    fn finish<'a>(id: PortId, v: Option<ValueRef<'a>>) -> Result<T::View<'a>, crate::NodeError> {
        typed::<T>(id, v.ok_or_else(|| empty(id))?)
    }
}

impl<T: PortType> Readable for InOut<T> {
    type Out<'a> = T::View<'a>;
    fn id(&self) -> PortId {
        self.id
    }
    fn finish<'a>(id: PortId, v: Option<ValueRef<'a>>) -> Result<T::View<'a>, crate::NodeError> {
        typed::<T>(id, v.ok_or_else(|| empty(id))?)
    }
}

impl<T: PortType> Readable for OptionalInput<T> {
    type Out<'a> = Option<T::View<'a>>;
    fn id(&self) -> PortId {
        self.id
    }
    fn finish<'a>(
        id: PortId,
        v: Option<ValueRef<'a>>,
    ) -> Result<Option<T::View<'a>>, crate::NodeError> {
        v.map(|v| typed::<T>(id, v)).transpose()
    }
}

/// Handles `Ctx::set` writes.
pub trait Writable: Copy {
    type Value: PortType;
    #[doc(hidden)]
    fn id(&self) -> PortId;
}

impl<T: PortType> Writable for Output<T> {
    type Value = T;
    fn id(&self) -> PortId {
        self.id
    }
}

impl<T: PortType> Writable for InOut<T> {
    type Value = T;
    fn id(&self) -> PortId {
        self.id
    }
}
