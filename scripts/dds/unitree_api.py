"""Unitree's request/response service types (`unitree_api`), declared for
Cyclone DDS's Python binding: the independent reference for randpol's
crates/randpol-go2-sdk/src/api.rs, and the types of the fake robot services
in services.py."""

from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
import cyclonedds.idl.types as t

MODULE = "unitree_api.msg.dds_."


@dataclass
@final
class RequestIdentity_(IdlStruct, typename=MODULE + "RequestIdentity_"):
    id: t.int64
    api_id: t.int64


@dataclass
@final
class RequestLease_(IdlStruct, typename=MODULE + "RequestLease_"):
    id: t.int64


@dataclass
@final
class RequestPolicy_(IdlStruct, typename=MODULE + "RequestPolicy_"):
    priority: t.int32
    noreply: bool


@dataclass
@final
class RequestHeader_(IdlStruct, typename=MODULE + "RequestHeader_"):
    identity: RequestIdentity_
    lease: RequestLease_
    policy: RequestPolicy_


@dataclass
@final
class Request_(IdlStruct, typename=MODULE + "Request_"):
    header: RequestHeader_
    parameter: str
    binary: t.sequence[t.uint8]


@dataclass
@final
class ResponseStatus_(IdlStruct, typename=MODULE + "ResponseStatus_"):
    code: t.int32


@dataclass
@final
class ResponseHeader_(IdlStruct, typename=MODULE + "ResponseHeader_"):
    identity: RequestIdentity_
    status: ResponseStatus_


@dataclass
@final
class Response_(IdlStruct, typename=MODULE + "Response_"):
    header: ResponseHeader_
    data: str
    binary: t.sequence[t.int8]


def request(id, api_id, parameter="", binary=(), lease=0, priority=0, noreply=False):
    return Request_(
        header=RequestHeader_(
            identity=RequestIdentity_(id=id, api_id=api_id),
            lease=RequestLease_(id=lease),
            policy=RequestPolicy_(priority=priority, noreply=noreply),
        ),
        parameter=parameter,
        binary=list(binary),
    )


def response(id, api_id, code=0, data="", binary=()):
    return Response_(
        header=ResponseHeader_(
            identity=RequestIdentity_(id=id, api_id=api_id),
            status=ResponseStatus_(code=code),
        ),
        data=data,
        binary=list(binary),
    )
